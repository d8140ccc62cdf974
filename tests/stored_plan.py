"""A plan as tests/data/push_reference.json stores it, and back: the one copy of the
format, shared by its writer (scripts/freeze_push_reference.py) and its reader
(push_reference.py).

A stored plan of K intervals is five JSON lists: ``box_pose`` and ``pusher_xy`` at the
K + 1 knots, ``pusher_velocity``, ``face`` and ``forces`` per interval. Times and contact
modes are not stored: the knots are spread evenly over the scenario's horizon, and the
plan check reads no modes (sticking stands for every contact).
"""

import numpy as np

from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory


def plan_arrays(trajectory):
    """The stored lists of ``trajectory`` (a ``PushTrajectory`` whose last row closes it)."""
    return {'box_pose': trajectory.box_pose.tolist(),
            'pusher_xy': trajectory.pusher_xy.tolist(),
            'pusher_velocity': trajectory.pusher_velocity[:-1].tolist(),
            'face': [int(face) for face in trajectory.face[:-1]],
            'forces': trajectory.forces[:-1].tolist()}


def stored_plan(arrays, duration):
    """The ``PushTrajectory`` of stored lists ``arrays``, its knots over ``duration`` s."""
    face = np.array(arrays['face'])
    return PushTrajectory.from_intervals(
        times=np.linspace(0.0, duration, len(face) + 1),
        pusher_xy=arrays['pusher_xy'], box_pose=arrays['box_pose'],
        pusher_velocity=arrays['pusher_velocity'], face=face,
        mode=np.where(face == NO_FACE, ContactMode.NONE, ContactMode.STICK),
        forces=arrays['forces'])
