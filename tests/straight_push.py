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


class ModelPush:
    """The model's own push of ``scenario``'s box, built move by move: each move drives
    the pusher at one velocity for some intervals (``fine_push_step``); ``box`` and
    ``pusher`` are where the last move left them."""

    def __init__(self, scenario):
        self.params = PushParams.from_scenario(scenario)
        self.dt = scenario.horizon.dt
        self.box, self.pusher = np.array(scenario.box.start), np.array(scenario.pusher.start)
        self._boxes, self._pushers = [self.box], [self.pusher]
        self._velocities, self._faces, self._modes = [], [], []

    def step(self, velocity, intervals, face=NO_FACE, mode=ContactMode.NONE):
        """The pusher at ``velocity`` for ``intervals``, on ``face`` in ``mode``."""
        for _ in range(intervals):
            self.box, self.pusher = fine_push_step(self.box, self.pusher, velocity,
                                                   self.dt, self.params)
            self._boxes.append(self.box)
            self._pushers.append(self.pusher)
            self._velocities.append(velocity)
            self._faces.append(face)
            self._modes.append(mode)

    def move(self, target, intervals, face=NO_FACE, mode=ContactMode.NONE):
        """The pusher straight to ``target`` in ``intervals`` at one velocity."""
        self.step((np.asarray(target) - self.pusher) / (intervals * self.dt), intervals,
                  face, mode)

    def trajectory(self) -> PushTrajectory:
        return PushTrajectory.from_intervals(
            self.dt * np.arange(len(self._boxes)), np.array(self._pushers),
            np.array(self._boxes), np.array(self._velocities), np.array(self._faces),
            np.array(self._modes, dtype=int))


def straight_reference(scenario) -> PushTrajectory:
    """The model's own straight push: two free intervals, then 7 cm on face 2 (stick)."""
    push = ModelPush(scenario)
    intervals, dt = scenario.horizon.intervals, scenario.horizon.dt
    contact_x = push.box[0] - push.params.half_size[0] - push.params.pusher_radius - 0.0009
    push.step(np.array([(contact_x - scenario.pusher.start[0]) / (2 * dt), 0.0]), 2)
    push.step(np.array([0.07 / ((intervals - 2) * dt), 0.0]), intervals - 2, 2,
              ContactMode.STICK)
    return push.trajectory()
