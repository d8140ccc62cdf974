"""Random scenes of the scene families beside fig4, for ``sa-experiment push --families``.

Each family is the shipped scenario of the same name (config/scenarios/) with its box
start and goal drawn from small ranges around the file's: ``open`` (open_reorient.yaml:
forward and a re-orientation of 0.25 to 0.4 rad in open space), ``wall``
(around_wall.yaml: sideways past the end of a wall, then forward), ``longbox``
(long_box_slippery.yaml: a 0.12 x 0.07 m box on low friction, forward then sideways
into a bay). ``fig4`` is ``experiments.push.random_scene`` (the study's own family).
"""

WORKSPACE = {'lower': [0.31, -0.21], 'upper': [0.59, 0.17]}


def open_scene(rng, name) -> dict:
    """open_reorient: forward 0.09 to 0.11 m, sideways up to 0.03 m, turn 0.25-0.4 rad."""
    x, y = rng.uniform(0.38, 0.40), rng.uniform(-0.02, 0.02)
    goal = [x + rng.uniform(0.09, 0.11), y + rng.uniform(0.0, 0.03), rng.uniform(0.25, 0.4)]
    return {
        'task': 'pushing', 'name': name,
        'box': {'size': [0.09, 0.09], 'height': 0.065, 'mass': 1.0, 'start': [x, y, 0.0]},
        'pusher': {'radius': 0.008, 'start': [x - 0.06, y], 'max_speed': 0.1},
        'friction': {'pusher_box': 0.3, 'box_table': 0.35},
        'goal': {'pose': goal, 'tolerance': {'position': 0.012, 'yaw': 0.12}},
        'workspace': WORKSPACE, 'walls': [],
        'horizon': {'intervals': 50, 'duration': 8.0},
    }


def wall_scene(rng, name) -> dict:
    """around_wall: a wall at x = 0.46 from y = 0.16 to 0.0 between box and goal."""
    x, y = rng.uniform(0.36, 0.38), rng.uniform(0.06, 0.08)
    goal = [rng.uniform(0.51, 0.53), rng.uniform(-0.09, -0.07), 0.0]
    return {
        'task': 'pushing', 'name': name,
        'box': {'size': [0.09, 0.09], 'height': 0.065, 'mass': 1.0, 'start': [x, y, 0.0]},
        'pusher': {'radius': 0.008, 'start': [x, y + 0.07], 'max_speed': 0.1},
        'friction': {'pusher_box': 0.3, 'box_table': 0.35},
        'goal': {'pose': goal, 'tolerance': {'position': 0.01, 'yaw': 0.1}},
        'workspace': WORKSPACE,
        'walls': [{'points': [[0.46, 0.16], [0.46, 0.0]], 'radius': 0.01, 'spacing': 0.015}],
        'horizon': {'intervals': 60, 'duration': 10.0},
    }


def longbox_scene(rng, name) -> dict:
    """long_box_slippery: a long light box on low friction, into a bay by a wall."""
    x, y = rng.uniform(0.39, 0.41), rng.uniform(0.05, 0.07)
    goal = [rng.uniform(0.47, 0.49), rng.uniform(-0.07, -0.05), 0.0]
    return {
        'task': 'pushing', 'name': name,
        'box': {'size': [0.12, 0.07], 'height': 0.05, 'mass': 0.6, 'start': [x, y, 0.0]},
        'pusher': {'radius': 0.008, 'start': [x - 0.07, y], 'max_speed': 0.1},
        'friction': {'pusher_box': 0.15, 'box_table': 0.25},
        'goal': {'pose': goal, 'tolerance': {'position': 0.01, 'yaw': 0.1}},
        'workspace': {'lower': [0.31, -0.21], 'upper': [0.575, 0.17]},
        'walls': [{'points': [[0.59, 0.02], [0.59, -0.14]], 'radius': 0.01,
                   'spacing': 0.015}],
        'horizon': {'intervals': 60, 'duration': 10.0},
    }


FAMILIES = {'open': open_scene, 'wall': wall_scene, 'longbox': longbox_scene}
