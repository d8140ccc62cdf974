"""The grid of worlds an open-loop (and later a closed-loop) execution is measured over.

Each entry differs from the planner's scenario in one way: pusher-box friction scaled by
0.5, 0.75 and 1.5; the box placed 0.5, 1 and 1.5 cm off in x and in y, or turned by 0.05
and 0.1 rad; the box 10 % smaller or larger; its centre of mass 1 cm off along box x;
noise on the reported pose; two kicks during the push. ``robustness_worlds`` builds the
worlds for a scenario, so every benchmark uses the same grid.
"""

from dataclasses import dataclass

from pusher_sim.world import Disturbance, World

PHYSICS_BACKENDS = ('model', 'mujoco')
KICK_TIMES_S = (5.0, 8.0)   # s after the trajectory is accepted: while the box is pushed


@dataclass(frozen=True)
class GridWorld:
    """One world of the grid."""

    name: str            # short key, e.g. 'friction_x0.5'
    description: str     # what differs, for tables
    world: World


def robustness_worlds(scenario) -> tuple:
    """The grid's ``GridWorld``s for ``scenario`` (a ``PushScenario``), nominal first."""
    mu_p = scenario.friction.pusher_box
    x, y, yaw = scenario.box.start
    length, width = scenario.box.size
    worlds = [GridWorld('nominal', 'nothing (the scenario)', World())]
    for scale in (0.5, 0.75, 1.5):
        worlds.append(GridWorld(f'friction_x{scale:g}',
                                f'pusher-box friction {mu_p * scale:.3g} (x{scale:g})',
                                World(pusher_box_friction=mu_p * scale)))
    for offset in (0.005, 0.01, 0.015):
        worlds.append(GridWorld(f'start_{100 * offset:g}cm',
                                f'box start +{100 * offset:g} cm in x and y',
                                World(box_start=(x + offset, y + offset, yaw))))
    for turn in (0.05, 0.1):
        worlds.append(GridWorld(f'start_yaw_{turn:g}', f'box start yaw +{turn:g} rad',
                                World(box_start=(x, y, yaw + turn))))
    for scale in (0.9, 1.1):
        worlds.append(GridWorld(f'size_x{scale:g}', f'box size x{scale:g} '
                                f'({length * scale:.3f} x {width * scale:.3f} m)',
                                World(box_size=(length * scale, width * scale))))
    worlds.append(GridWorld('com_1cm', 'centre of mass 1 cm off along box x',
                            World(com_offset=(0.01, 0.0))))
    worlds.append(GridWorld('pose_noise', '/box/pose noise 2 mm, 0.02 rad, delay 0.05 s',
                            World(position_noise_m=0.002, yaw_noise_rad=0.02,
                                  pose_delay_s=0.05, seed=1)))
    worlds.append(GridWorld(
        'kicks', f'kicks 1 cm at {KICK_TIMES_S[0]:g} s, 2 cm at {KICK_TIMES_S[1]:g} s',
        World(disturbances=(Disturbance(t=KICK_TIMES_S[0], dx=0.01, dy=0.0, dyaw=0.0),
                            Disturbance(t=KICK_TIMES_S[1], dx=0.0, dy=-0.02, dyaw=0.05)))))
    return tuple(worlds)
