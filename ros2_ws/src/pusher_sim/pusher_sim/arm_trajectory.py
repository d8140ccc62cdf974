"""Arm trajectories as the simulated controller accepts them, and the reference they give.

Validation follows ros2_control's joint_trajectory_controller (allow_partial_joints_goal
true, allow_nonzero_velocity_at_trajectory_end false, a position command interface): joint
names present, unique and known; at least one point; every point with positions of the
right size, velocities and accelerations empty or of that size, no effort; times strictly
increasing; the last point at rest; a trajectory stamped in the past that has also ended
is refused; stamp zero means "start now". On top of that it refuses NaN and infinite
values, positions outside the joint limits and point velocities above the joint's
velocity limit (huge velocities would overflow the spline below). Each refusal is one
``InputError`` line.

Between points the reference is a cubic Hermite spline when the points carry velocities
and linear otherwise, like the controller's interpolation; before the first point it runs
from where the arm was when the trajectory was accepted.
"""

from dataclasses import dataclass
import math

import numpy as np

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.trajectories import joint_trajectory_arrays

# The controller's test for "at rest" at the end: |v| above a float's epsilon is motion.
_REST_VELOCITY = float(np.finfo(np.float32).eps)
_LIMIT_SLACK_RAD = 1e-9
_VELOCITY_SLACK = 1e-6        # relative, for limits rounded on the way through a message


@dataclass(frozen=True)
class ArmTrajectory:
    """An accepted arm trajectory."""

    joint_names: tuple          # the joints it moves; every other joint holds
    start_time: float           # s on the simulator's clock when time_from_start is 0
    times: np.ndarray           # (N,) s, time_from_start of each point
    positions: np.ndarray       # (N, k) rad
    velocities: np.ndarray | None   # (N, k) rad/s, or None when the points have none

    @property
    def end_time(self) -> float:
        """Clock time of the trajectory's last point, s."""
        return self.start_time + float(self.times[-1])


def validate_arm_trajectory(lists, accelerations, efforts, stamp_s, now_s, limits,
                            velocity_limits=None) -> ArmTrajectory:
    """The ``ArmTrajectory`` of a message's content, or ``InputError`` saying why not.

    ``lists`` is a ``JointTrajectoryLists``; ``accelerations`` and ``efforts`` hold one
    tuple per point (empty when the point has none); ``stamp_s`` is the header stamp in
    seconds (0: start now); ``limits`` maps every known joint to (lower, upper) rad;
    ``velocity_limits`` (optional) maps joints to their speed limit in rad/s.
    """
    times, positions, velocities = joint_trajectory_arrays(
        lists, known_names=tuple(limits), min_points=1)
    width = len(lists.joint_names)
    for index, (acceleration, effort) in enumerate(zip(accelerations, efforts, strict=True)):
        if len(acceleration) not in (0, width):
            raise InputError(f'point {index} has {len(acceleration)} accelerations for '
                             f'{width} joints')
        if not all(math.isfinite(value) for value in acceleration):
            raise InputError(f'point {index} has a NaN or infinite acceleration')
        if len(effort):
            raise InputError(f'point {index} has effort values: trajectories with effort '
                             'are not supported (position command interface)')
    if velocities is not None:
        moving = np.abs(velocities[-1]) > _REST_VELOCITY
        if np.any(moving):
            joint = lists.joint_names[int(np.argmax(moving))]
            raise InputError(f'the last point is not at rest: joint {joint} has velocity '
                             f'{velocities[-1][int(np.argmax(moving))]:g} rad/s')
    if velocities is not None and velocity_limits is not None:
        _check_velocity_limits(lists.joint_names, velocities, velocity_limits)
    for column, joint in enumerate(lists.joint_names):
        lower, upper = limits[joint]
        column_values = positions[:, column]
        outside = (column_values < lower - _LIMIT_SLACK_RAD) | \
            (column_values > upper + _LIMIT_SLACK_RAD)
        if np.any(outside):
            index = int(np.argmax(outside))
            raise InputError(f'point {index}: joint {joint} at {column_values[index]:.4f} rad '
                             f'is outside its limits [{lower:.4f}, {upper:.4f}]')
    if not math.isfinite(stamp_s):
        raise InputError('header stamp is not finite')
    start_time = now_s if stamp_s == 0.0 else stamp_s
    if stamp_s != 0.0 and start_time + times[-1] < now_s:
        raise InputError(f'trajectory stamped at {stamp_s:.3f} s ends at '
                         f'{start_time + times[-1]:.3f} s, before now ({now_s:.3f} s)')
    return ArmTrajectory(joint_names=tuple(lists.joint_names), start_time=start_time,
                         times=times, positions=positions, velocities=velocities)


def _check_velocity_limits(joint_names, velocities, velocity_limits):
    for column, joint in enumerate(joint_names):
        limit = velocity_limits.get(joint)
        if limit is None:
            continue
        speeds = np.abs(velocities[:, column])
        over = speeds > limit * (1.0 + _VELOCITY_SLACK)
        if np.any(over):
            index = int(np.argmax(over))
            raise InputError(f'point {index}: joint {joint} velocity '
                             f'{velocities[index, column]:g} rad/s is above its limit '
                             f'{limit:g} rad/s')


class TrajectoryReference:
    """Where an accepted trajectory wants its joints at a given time."""

    def __init__(self, trajectory, start_positions):
        """``start_positions`` (k,): the trajectory's joints when it was accepted."""
        self.trajectory = trajectory
        start = np.asarray(start_positions, dtype=float)
        times, positions = trajectory.times, trajectory.positions
        velocities = trajectory.velocities
        if times[0] > 0.0:   # run from where the arm is to the first point
            times = np.concatenate([[0.0], times])
            positions = np.vstack([start, positions])
            if velocities is not None:
                velocities = np.vstack([np.zeros_like(start), velocities])
        self._times, self._positions, self._velocities = times, positions, velocities
        self._start = start

    def sample(self, now_s) -> np.ndarray:
        """Reference positions (k,) at clock time ``now_s``."""
        elapsed = now_s - self.trajectory.start_time
        times = self._times
        if elapsed < 0.0:   # stamped in the future: hold until it starts
            return self._start.copy()
        if elapsed >= times[-1]:
            return self._positions[-1].copy()
        segment = int(np.searchsorted(times, elapsed, side='right')) - 1
        t0, t1 = times[segment], times[segment + 1]
        p0, p1 = self._positions[segment], self._positions[segment + 1]
        duration = t1 - t0
        s = (elapsed - t0) / duration
        if self._velocities is None:
            return p0 + s * (p1 - p0)
        v0, v1 = self._velocities[segment] * duration, self._velocities[segment + 1] * duration
        h00, h10 = 2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s
        h01, h11 = -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2
        return h00 * p0 + h10 * v0 + h01 * p1 + h11 * v1

    def progress(self, now_s) -> float:
        """Share of the trajectory's duration elapsed at ``now_s``, in [0, 1]."""
        duration = float(self.trajectory.times[-1])
        elapsed = now_s - self.trajectory.start_time
        if duration <= 0.0:
            return 1.0 if elapsed >= 0.0 else 0.0
        return float(min(1.0, max(0.0, elapsed / duration)))
