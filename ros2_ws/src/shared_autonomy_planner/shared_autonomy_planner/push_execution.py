"""From a planned push to an arm motion: approach from above, push, retreat.

The plan gives the pusher's path on the table; the robot's kinematics turn it into joint
positions. Around the push the tool arrives above the first contact-free point, descends
onto the table, follows the path and rises again, so it never sweeps through the box on
its way in or out. Quasi-static pushing does not depend on speed, so a path too fast for
a joint is slowed down as a whole (same geometry, longer times) instead of being refused.
"""

from dataclasses import dataclass
import math

import numpy as np

from shared_autonomy_planner.errors import InputError
from shared_autonomy_planner.robot.kinematics import JointVelocityLimitExceeded, RobotKinematics
from shared_autonomy_planner.trajectories import PushTrajectory

MIN_POINT_GAP_S = 0.01   # s: a horizon's knot nearer than this to its start is left out


@dataclass(frozen=True)
class ArmMotionSettings:
    """How the planner turns a pusher path into an arm trajectory."""

    approach_height_m: float = 0.05        # m above the pushing height to arrive and leave
    approach_time_s: float = 1.0           # s to descend onto the table, and to rise again
    travel_speed_fraction: float = 0.3     # of the velocity limits, for the move to the path
    velocity_limit_fraction: float = 0.9   # joint speeds stay below this share of the limits
    min_travel_time_s: float = 1.0         # s, shortest move from the current pose

    def __post_init__(self):
        for name in ('approach_height_m', 'approach_time_s', 'min_travel_time_s'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise InputError(f'{name} must be a positive number, got {value}')
        for name in ('travel_speed_fraction', 'velocity_limit_fraction'):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise InputError(f'{name} must be in (0, 1], got {value}')


@dataclass(frozen=True)
class ArmMotion:
    """The arm trajectory of one push: the IK joints over time."""

    joint_names: tuple            # the IK joints, by name
    times: np.ndarray             # (M,) s from the start of the trajectory
    positions: np.ndarray         # (M, k) rad
    velocities: np.ndarray        # (M, k) rad/s
    push_start_s: float           # s at which the tool is on the table at the path's start
    time_scale: float             # >= 1: how much the plan's timing was slowed down
    max_position_error_m: float   # largest IK tip error along the path


def kinematics_for_arm(urdf_text, arm_config) -> RobotKinematics:
    """The robot's kinematics from /robot_description text and the arm's configuration."""
    return RobotKinematics.from_urdf_string(urdf_text, arm_config,
                                            source='/robot_description')


def arm_motion_for_push(kinematics, push: PushTrajectory, current_positions,
                        settings) -> ArmMotion:
    """``ArmMotion`` that executes the pusher path of ``push`` (a ``PushTrajectory``).

    ``current_positions`` maps joint names to where the arm is now (from /joint_states);
    joints it does not name start from the configured home posture. Raises
    ``UnreachableWaypoint`` when a point of the path, or the approach above it, is out of
    reach.
    """
    start = dict(kinematics.home_positions)
    start.update({name: value for name, value in current_positions.items()
                  if name in start})
    raised = kinematics.config.tool_height + settings.approach_height_m
    first, last = push.pusher_xy[:1], push.pusher_xy[-1:]
    above_first = kinematics.solve_tool_path(first, [0.0], start, heights=[raised])
    path, time_scale = _timed_path(kinematics, push, _with(start, above_first, 0),
                                   settings.velocity_limit_fraction)
    above_last = kinematics.solve_tool_path(last, [0.0], _with(start, path, -1),
                                            heights=[raised])
    names = path.joint_names
    current = np.array([start[name] for name in names])
    travel = _travel_time(current, above_first.positions[0],
                          [kinematics.velocity_limits[name] for name in names], settings)
    push_start = travel + settings.approach_time_s
    path_times = push_start + (path.times - path.times[0])
    times = np.concatenate([[travel], path_times, [path_times[-1] + settings.approach_time_s]])
    positions = np.vstack([above_first.positions, path.positions, above_last.positions])
    velocities = np.vstack([np.zeros((1, len(names))), path.velocities,
                            np.zeros((1, len(names)))])
    velocities[1] = velocities[-2] = 0.0   # the tool rests where it lands and lifts off
    return ArmMotion(joint_names=names, times=times, positions=positions,
                     velocities=velocities, push_start_s=float(push_start),
                     time_scale=time_scale, max_position_error_m=path.max_position_error_m)


def _timed_path(kinematics, push, start, velocity_fraction):
    """IK of the path, slowed down uniformly until every joint is within its share."""
    times = push.times - push.times[0]
    try:
        path = kinematics.solve_tool_path(push.pusher_xy, times, start)
        scale = 1.0
    except JointVelocityLimitExceeded as error:
        # Positions do not depend on timing: stretching time by the ratio makes it fit.
        scale = abs(error.velocity) / error.limit * 1.001
        path = kinematics.solve_tool_path(push.pusher_xy, times * scale, start)
    limits = np.array([kinematics.velocity_limits[name] for name in path.joint_names])
    share = float(np.max(np.abs(path.velocities) / limits))
    if share > velocity_fraction:
        stretch = share / velocity_fraction
        scale *= stretch
        path = _stretched(path, stretch)
    return path, scale


def _stretched(path, stretch):
    from dataclasses import replace

    return replace(path, times=path.times * stretch, velocities=path.velocities / stretch)


def _travel_time(current, target, limits, settings):
    needed = np.abs(np.asarray(target) - current) / (
        settings.travel_speed_fraction * np.asarray(limits))
    return max(settings.min_travel_time_s, float(np.max(needed)))


def _with(start, solution, row):
    """``start`` with the IK joints set to one row of ``solution``."""
    positions = dict(start)
    positions.update(zip(solution.joint_names, solution.positions[row], strict=True))
    return positions


def arm_motion_for_horizon(kinematics, times, pusher_xy, current_positions,
                           start_s=0.0) -> ArmMotion:
    """``ArmMotion`` of one receding horizon: the IK of its pusher path from where the arm
    is now (no approach or retreat: the tool is already on the table).

    ``times`` (N,) s from when the horizon was measured, ``pusher_xy`` (N, 2) m;
    ``start_s``: how long ago that was (the solve's time). The motion is the path from
    ``start_s`` on (the point there interpolated, knots less than ``MIN_POINT_GAP_S``
    after it left out), its times from now: what the horizon says from now, not from the
    past. Raises ``UnreachableWaypoint`` or ``JointVelocityLimitExceeded`` (the horizon
    is not stretched: the loop keeps time), ``InputError`` when ``start_s`` leaves less
    than one knot. The last point is at rest: the next horizon replaces the motion before
    it ends, and when none comes the arm stops there (a controller refuses a trajectory
    that ends moving).
    """
    times = np.asarray(times, float)
    pusher_xy = np.asarray(pusher_xy, float)
    start_s = float(start_s)
    if not math.isfinite(start_s) or start_s < 0.0:
        raise InputError(f'horizon start must be a time >= 0 s, got {start_s}')
    if start_s > 0.0 and len(times) > 1:
        later = times > times[0] + start_s + MIN_POINT_GAP_S
        if not np.any(later):
            raise InputError(f'the horizon ({times[-1] - times[0]:.3f} s) ends before '
                             f'{start_s:.3f} s from its start')
        at = times[0] + start_s
        first = np.array([[np.interp(at, times, pusher_xy[:, i]) for i in range(2)]])
        pusher_xy = np.vstack([first, pusher_xy[later]])
        times = np.concatenate([[0.0], times[later] - at])
    start = dict(kinematics.home_positions)
    start.update({name: value for name, value in current_positions.items()
                  if name in start})
    path = kinematics.solve_tool_path(pusher_xy, times, start)
    velocities = np.array(path.velocities, dtype=float)
    velocities[-1] = 0.0
    return ArmMotion(joint_names=path.joint_names, times=np.asarray(path.times, float),
                     positions=path.positions, velocities=velocities, push_start_s=0.0,
                     time_scale=1.0, max_position_error_m=path.max_position_error_m)
