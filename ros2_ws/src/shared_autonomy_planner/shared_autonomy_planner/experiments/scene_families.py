"""Random scenes of the scene families beside fig4, for ``sa-experiment push --families``.

Each family is the shipped scenario of the same name (config/scenarios/) with its box
start and goal drawn from small ranges around the file's: ``open`` (open_reorient.yaml:
forward and a re-orientation of 0.25 to 0.4 rad in open space), ``wall``
(around_wall.yaml: sideways past the end of a wall, then forward), ``longbox``
(long_box_slippery.yaml: a 0.12 x 0.07 m box on low friction, forward then sideways
into a bay). ``fig4`` is ``experiments.push.random_scene`` (the study's own family).
One builder (``family_scene``) makes every family from its row of ``FAMILY_TABLE``.
"""

from dataclasses import dataclass
from functools import partial

WORKSPACE = {'lower': [0.31, -0.21], 'upper': [0.59, 0.17]}
ROUND_BOX = {'size': [0.09, 0.09], 'height': 0.065, 'mass': 1.0}
NORMAL_FRICTION = {'pusher_box': 0.3, 'box_table': 0.35}


@dataclass(frozen=True)
class Family:
    """What a family's scenes share, and the ranges their start and goal are drawn from.

    ``start_x``, ``start_y``: (low, high) of the box start (yaw 0). ``goal``: per goal
    coordinate (x, y, yaw), a (low, high) range drawn in that order or a fixed number;
    with ``goal_from_start`` the drawn values are offsets from the start. The pusher
    starts at the box start plus ``pusher_offset``.
    """

    start_x: tuple
    start_y: tuple
    goal: tuple
    goal_from_start: bool
    pusher_offset: tuple
    box: dict
    friction: dict
    tolerance: dict
    walls: tuple
    horizon: dict
    workspace: dict


FAMILY_TABLE = {
    # open_reorient: forward 0.09 to 0.11 m, sideways up to 0.03 m, turn 0.25-0.4 rad
    'open': Family(
        start_x=(0.38, 0.40), start_y=(-0.02, 0.02),
        goal=((0.09, 0.11), (0.0, 0.03), (0.25, 0.4)), goal_from_start=True,
        pusher_offset=(-0.06, 0.0), box=ROUND_BOX, friction=NORMAL_FRICTION,
        tolerance={'position': 0.012, 'yaw': 0.12}, walls=(),
        horizon={'intervals': 50, 'duration': 8.0}, workspace=WORKSPACE),
    # around_wall: a wall at x = 0.46 from y = 0.16 to 0.0 between box and goal
    'wall': Family(
        start_x=(0.36, 0.38), start_y=(0.06, 0.08),
        goal=((0.51, 0.53), (-0.09, -0.07), 0.0), goal_from_start=False,
        pusher_offset=(0.0, 0.07), box=ROUND_BOX, friction=NORMAL_FRICTION,
        tolerance={'position': 0.01, 'yaw': 0.1},
        walls=({'points': [[0.46, 0.16], [0.46, 0.0]], 'radius': 0.01, 'spacing': 0.015},),
        horizon={'intervals': 60, 'duration': 10.0}, workspace=WORKSPACE),
    # long_box_slippery: a long light box on low friction, into a bay by a wall
    'longbox': Family(
        start_x=(0.39, 0.41), start_y=(0.05, 0.07),
        goal=((0.47, 0.49), (-0.07, -0.05), 0.0), goal_from_start=False,
        pusher_offset=(-0.07, 0.0), box={'size': [0.12, 0.07], 'height': 0.05, 'mass': 0.6},
        friction={'pusher_box': 0.15, 'box_table': 0.25},
        tolerance={'position': 0.01, 'yaw': 0.1},
        walls=({'points': [[0.59, 0.02], [0.59, -0.14]], 'radius': 0.01, 'spacing': 0.015},),
        horizon={'intervals': 60, 'duration': 10.0},
        workspace={'lower': [0.31, -0.21], 'upper': [0.575, 0.17]}),
}


def family_scene(family: Family, rng, name) -> dict:
    """A scenario mapping of ``family`` named ``name``, its start and goal drawn by ``rng``
    (numpy Generator; the start x, y, then each drawn goal coordinate in order)."""
    x, y = rng.uniform(*family.start_x), rng.uniform(*family.start_y)
    start = (x, y, 0.0)
    goal = [float(entry) if isinstance(entry, (int, float)) else rng.uniform(*entry)
            for entry in family.goal]
    if family.goal_from_start:
        goal = [origin + offset for origin, offset in zip(start, goal, strict=True)]
    return {
        'task': 'pushing', 'name': name,
        'box': {**family.box, 'size': list(family.box['size']), 'start': [x, y, 0.0]},
        'pusher': {'radius': 0.008, 'start': [x + family.pusher_offset[0],
                                              y + family.pusher_offset[1]],
                   'max_speed': 0.1},
        'friction': dict(family.friction),
        'goal': {'pose': goal, 'tolerance': dict(family.tolerance)},
        'workspace': {key: list(value) for key, value in family.workspace.items()},
        'walls': [{**wall, 'points': [list(point) for point in wall['points']]}
                  for wall in family.walls],
        'horizon': dict(family.horizon),
    }


FAMILIES = {name: partial(family_scene, family) for name, family in FAMILY_TABLE.items()}
