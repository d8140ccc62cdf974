"""Trajectories as named joints over time: the content of a JointTrajectory, without ROS.

Two kinds travel through the node graph. The pushing motion of the human's demonstration
(``/heuristic/demonstration``) and of the optimised plan (``/planner/plan``) is written as
seven *virtual joints*: pusher x, y, box x, y, yaw, contact mode and contact face. The arm
command (``/arm_controller/joint_trajectory``) uses the robot's own joint names. This module
converts between NumPy arrays and the plain lists a message holds, and validates what
arrives: one ``InputError`` with a one-line reason for anything a node must drop.
"""

from dataclasses import dataclass

import numpy as np

from shared_autonomy_planner.errors import InputError

PUSHER_X, PUSHER_Y, BOX_X, BOX_Y, BOX_YAW, CONTACT_MODE, CONTACT_FACE = range(7)
VIRTUAL_JOINT_NAMES = (
    'pusher_x', 'pusher_y', 'box_x', 'box_y', 'box_yaw', 'contact_mode', 'contact_face')

# Contact mode codes of the Demonstration contract, and the box faces (-1: no contact).
MODE_NONE, MODE_STICK, MODE_SLIDE_POS, MODE_SLIDE_NEG = range(4)
MODE_NAMES = ('none', 'stick', 'slide_pos', 'slide_neg')
NO_FACE = -1
FACE_COUNT = 4


@dataclass(frozen=True)
class JointTrajectoryLists:
    """What a trajectory_msgs/JointTrajectory holds, as plain Python values."""

    joint_names: tuple          # str per joint
    times: tuple                # s, time_from_start of each point
    positions: tuple            # one tuple of floats per point, in joint_names order
    velocities: tuple           # same shape as positions; () when the message has none


@dataclass(frozen=True)
class PushMotion:
    """A pusher-box motion sampled in time: the content of the virtual-joint trajectory."""

    times: np.ndarray            # (N,) s from the start, strictly increasing
    pusher_xy: np.ndarray        # (N, 2) m, table frame
    box_pose: np.ndarray         # (N, 3) m, m, rad, table frame
    pusher_velocity: np.ndarray  # (N, 2) m/s
    mode: np.ndarray             # (N,) int, MODE_NONE..MODE_SLIDE_NEG
    face: np.ndarray             # (N,) int, NO_FACE or 0:+x, 1:+y, 2:-x, 3:-y (box frame)

    @property
    def in_contact(self):
        return self.mode != MODE_NONE

    def contact_phases(self):
        """Maximal runs of samples in contact on one face, as (t_start, t_end, face)."""
        phases = []
        start = None
        for index in range(len(self.times) + 1):
            face = int(self.face[index]) if index < len(self.times) else NO_FACE
            if start is not None and face != int(self.face[start]):
                phases.append((float(self.times[start]), float(self.times[index - 1]),
                               int(self.face[start])))
                start = None
            if start is None and face != NO_FACE:
                start = index
        return phases


def push_motion_from_arrays(times, pusher_xy, box_pose, pusher_velocity, mode, face):
    """A validated ``PushMotion``; ``InputError`` naming the first problem found.

    ``pusher_velocity``, ``mode`` and ``face`` may have one row fewer than ``times`` (a
    control per interval, as a transcription gives): the last sample then holds the pusher
    still and keeps the last contact.
    """
    times = _float_array('times', times, ndim=1)
    count = len(times)
    if count < 2:
        raise InputError(f'a push motion needs at least 2 samples, got {count}')
    _check_increasing(times)
    pusher_xy = _rows('pusher_xy', pusher_xy, count, 2)
    box_pose = _rows('box_pose', box_pose, count, 3)
    pusher_velocity = _per_knot('pusher_velocity', pusher_velocity, count, 2, hold_last=False)
    mode = _integer_codes('mode', _per_knot('mode', mode, count, None, hold_last=True),
                          MODE_NONE, MODE_SLIDE_NEG)
    face = _integer_codes('face', _per_knot('face', face, count, None, hold_last=True),
                          NO_FACE, FACE_COUNT - 1)
    _check_contact_consistent(mode, face)
    return PushMotion(times=times, pusher_xy=pusher_xy, box_pose=box_pose,
                      pusher_velocity=pusher_velocity, mode=mode, face=face)


def push_motion_of(trajectory):
    """The ``PushMotion`` of a Demonstration, a PushPlan or anything with their fields."""
    try:
        fields = (trajectory.times, trajectory.pusher_xy, trajectory.box_pose,
                  trajectory.pusher_velocity, trajectory.mode, trajectory.face)
    except AttributeError as error:
        raise InputError(f'not a push trajectory: {error}') from None
    return push_motion_from_arrays(*fields)


def virtual_joint_trajectory(motion):
    """The virtual-joint ``JointTrajectoryLists`` of a ``PushMotion``."""
    positions = np.column_stack([
        motion.pusher_xy, motion.box_pose,
        motion.mode.astype(float), motion.face.astype(float)])
    velocities = np.zeros_like(positions)
    velocities[:, PUSHER_X:PUSHER_Y + 1] = motion.pusher_velocity
    return JointTrajectoryLists(
        joint_names=VIRTUAL_JOINT_NAMES,
        times=tuple(float(t) for t in motion.times),
        positions=_as_tuples(positions),
        velocities=_as_tuples(velocities))


def push_motion_from_joint_trajectory(lists, min_points=2):
    """Read a virtual-joint trajectory back; joints may come in any order, by name."""
    times, positions, velocities = joint_trajectory_arrays(
        lists, known_names=VIRTUAL_JOINT_NAMES, min_points=min_points)
    missing = [name for name in VIRTUAL_JOINT_NAMES if name not in lists.joint_names]
    if missing:
        raise InputError(f'virtual-joint trajectory lacks joints: {", ".join(missing)}')
    columns = [list(lists.joint_names).index(name) for name in VIRTUAL_JOINT_NAMES]
    positions = positions[:, columns]
    if velocities is None:
        raise InputError('virtual-joint trajectory has no velocities (pusher velocity)')
    velocities = velocities[:, columns]
    return push_motion_from_arrays(
        times=times,
        pusher_xy=positions[:, PUSHER_X:PUSHER_Y + 1],
        box_pose=positions[:, BOX_X:BOX_YAW + 1],
        pusher_velocity=velocities[:, PUSHER_X:PUSHER_Y + 1],
        mode=positions[:, CONTACT_MODE],
        face=positions[:, CONTACT_FACE])


def arm_joint_trajectory(joint_names, times, positions, velocities):
    """The ``JointTrajectoryLists`` of an arm motion given as arrays (one row per point)."""
    lists = JointTrajectoryLists(
        joint_names=tuple(str(name) for name in joint_names),
        times=tuple(float(t) for t in np.asarray(times, dtype=float)),
        positions=_as_tuples(np.asarray(positions, dtype=float)),
        velocities=_as_tuples(np.asarray(velocities, dtype=float)))
    joint_trajectory_arrays(lists, known_names=None, min_points=1)
    return lists


def joint_trajectory_arrays(lists, known_names=None, min_points=1):
    """Validate ``lists`` and return ``times (N,)``, ``positions (N, n)``, ``velocities``.

    ``velocities`` is ``None`` when the trajectory has none. Checks, as ros2_control's
    joint_trajectory_controller does and stricter: names present, unique and (when
    ``known_names`` is given) known; every point of the right size; finite values; times
    strictly increasing and not negative.
    """
    names = list(lists.joint_names)
    if not names:
        raise InputError('trajectory has no joint names')
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise InputError(f'trajectory repeats joint names: {", ".join(duplicates)}')
    if known_names is not None:
        unknown = [name for name in names if name not in known_names]
        if unknown:
            raise InputError(f'trajectory has unknown joints: {", ".join(unknown)}')
    count = len(lists.positions)
    if count < min_points:
        raise InputError(f'trajectory has {count} points, needs at least {min_points}')
    if len(lists.times) != count:
        raise InputError(f'trajectory has {len(lists.times)} times for {count} points')
    times = _float_array('time_from_start', lists.times, ndim=1)
    if count and times[0] < 0.0:
        raise InputError(f'time_from_start of point 0 is negative ({times[0]:g} s)')
    _check_increasing(times)
    positions = _point_matrix('positions', lists.positions, len(names))
    velocities = None
    if len(lists.velocities):
        if len(lists.velocities) != count:
            raise InputError(f'trajectory has {len(lists.velocities)} velocity rows for '
                             f'{count} points')
        velocities = _point_matrix('velocities', lists.velocities, len(names))
    return times, positions, velocities


def _point_matrix(what, rows, width):
    for index, row in enumerate(rows):
        if len(row) != width:
            raise InputError(f'point {index} has {len(row)} {what} for {width} joints')
    matrix = np.asarray(rows, dtype=float).reshape(len(rows), width)
    _check_finite(what, matrix)
    return matrix


def _float_array(what, values, ndim):
    try:
        array = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f'{what} is not numeric') from None
    if array.ndim != ndim:
        raise InputError(f'{what} has shape {array.shape}, expected {ndim} dimension(s)')
    _check_finite(what, array)
    return array


def _check_finite(what, array):
    bad = np.argwhere(~np.isfinite(array))
    if len(bad):
        raise InputError(f'{what} holds a NaN or infinite value at index '
                         f'{tuple(int(i) for i in bad[0])}')


def _check_increasing(times):
    steps = np.diff(times)
    if np.any(steps <= 0.0):
        index = int(np.argmax(steps <= 0.0)) + 1
        raise InputError(f'times are not strictly increasing at point {index} '
                         f'({times[index - 1]:g} s then {times[index]:g} s)')


def _rows(what, values, count, width):
    array = _float_array(what, values, ndim=2)
    if array.shape != (count, width):
        raise InputError(f'{what} has shape {array.shape}, expected ({count}, {width})')
    return array


def _per_knot(what, values, count, width, hold_last):
    """Values per sample, completing a per-interval array (one row short) at the end."""
    array = _float_array(what, values, ndim=1 if width is None else 2)
    if len(array) == count - 1:
        last = array[-1:] if hold_last and len(array) else np.zeros((1,) + array.shape[1:])
        array = np.concatenate([array, last])
    expected = (count,) if width is None else (count, width)
    if array.shape != expected:
        raise InputError(f'{what} has shape {array.shape}, expected {expected}')
    return array


def _integer_codes(what, values, lowest, highest):
    codes = np.rint(values)
    if np.any(np.abs(values - codes) > 1e-6) or np.any((codes < lowest) | (codes > highest)):
        index = int(np.argmax((np.abs(values - codes) > 1e-6) | (codes < lowest)
                              | (codes > highest)))
        raise InputError(f'{what} at sample {index} is {values[index]:g}, expected an '
                         f'integer in {lowest}..{highest}')
    return codes.astype(int)


def _check_contact_consistent(mode, face):
    wrong = (mode != MODE_NONE) != (face != NO_FACE)
    if np.any(wrong):
        index = int(np.argmax(wrong))
        raise InputError(f'sample {index} has contact mode {MODE_NAMES[mode[index]]!r} with '
                         f'face {face[index]}: a face is given exactly when in contact')


def _as_tuples(matrix):
    return tuple(tuple(float(value) for value in row) for row in matrix)
