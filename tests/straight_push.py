"""The short straight push of the closed-loop tests (ROS-free and through DDS).

A box pushed 7 cm on its -x face after a two-interval approach, and the model's own push
of it (push_step integrated), a consistent plan to track.
"""

import numpy as np

from shared_autonomy_planner.problems.pushing.physics import push_step, PushParams
from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory

STRAIGHT = {
    'task': 'pushing', 'name': 'straight',
    'box': {'size': [0.09, 0.09], 'height': 0.065, 'start': [0.40, 0.0, 0.0]},
    'pusher': {'radius': 0.008, 'start': [0.34, 0.0], 'max_speed': 0.1},
    'friction': {'pusher_box': 0.3, 'box_table': 0.35},
    'goal': {'pose': [0.47, 0.0, 0.0], 'tolerance': {'position': 0.01, 'yaw': 0.1}},
    'workspace': {'lower': [0.31, -0.21], 'upper': [0.59, 0.17]},
    'obstacles': [{'center': [0.45, 0.12], 'radius': 0.02}],
    'horizon': {'intervals': 16, 'duration': 3.2},
}


def fine_push_step(box, pusher, velocity, dt, params, substeps=20):
    """The model's push over one interval ``dt``, integrated in ``substeps`` steps:
    (box pose, pusher centre) at its end."""
    for _ in range(substeps):
        step = push_step(box, pusher, velocity, dt / substeps, params)
        box, pusher = step.box_pose, step.pusher_xy
    return box, pusher


def straight_reference(scenario) -> PushTrajectory:
    """The model's own straight push: two free intervals, then 7 cm on face 2 (stick)."""
    params = PushParams.from_scenario(scenario)
    intervals, dt = scenario.horizon.intervals, scenario.horizon.dt
    box = np.array(scenario.box.start)
    pusher = np.array(scenario.pusher.start)
    contact_x = box[0] - params.half_size[0] - params.pusher_radius - 0.0009
    boxes, pushers, velocities, faces, modes = [box], [pusher], [], [], []
    for k in range(intervals):
        if k < 2:
            velocity = np.array([(contact_x - scenario.pusher.start[0]) / (2 * dt), 0.0])
            face, mode = NO_FACE, ContactMode.NONE
        else:
            velocity = np.array([0.07 / ((intervals - 2) * dt), 0.0])
            face, mode = 2, ContactMode.STICK
        box, pusher = fine_push_step(box, pusher, velocity, dt, params)
        boxes.append(box)
        pushers.append(pusher)
        velocities.append(velocity)
        faces.append(face)
        modes.append(mode)
    return PushTrajectory.from_intervals(dt * np.arange(intervals + 1), np.array(pushers),
                                         np.array(boxes), np.array(velocities),
                                         np.array(faces), np.array(modes, dtype=int))
