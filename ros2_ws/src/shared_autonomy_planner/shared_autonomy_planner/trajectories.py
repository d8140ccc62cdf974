"""Push trajectories and contact modes, and trajectories as named joints over time.

``PushTrajectory`` is the one type of a pusher-box motion sampled in time: the human's
demonstration (x_H, u_H, z_H), the optimiser's plan and what ``/heuristic/demonstration``
and ``/planner/plan`` carry. ``ContactMode`` is the one vocabulary of contact modes.

On the wire the motion is written as seven *virtual joints*: pusher x, y, box x, y, yaw,
contact mode and contact face. The arm command (``/arm_controller/joint_trajectory``)
uses the robot's own joint names. This module converts between NumPy arrays and the
plain lists a message holds, and validates what arrives: one ``InputError`` with a
one-line reason for anything a node must drop.
"""

from dataclasses import dataclass, replace
from enum import IntEnum

import numpy as np

from shared_autonomy_planner.errors import InputError

PUSHER_X, PUSHER_Y, BOX_X, BOX_Y, BOX_YAW, CONTACT_MODE, CONTACT_FACE = range(7)
VIRTUAL_JOINT_NAMES = (
    'pusher_x', 'pusher_y', 'box_x', 'box_y', 'box_yaw', 'contact_mode', 'contact_face')

NO_FACE = -1        # the face code of a sample without contact
FACE_COUNT = 4      # faces 0: +x, 1: +y, 2: -x, 3: -y of the box frame


class ContactMode(IntEnum):
    """How the pusher touches the box over an interval; the values are the wire codes.

    ``SLIDE_POS`` and ``SLIDE_NEG``: the pusher slips along ``+t`` or ``-t`` of the face
    (its tangent, the outward normal turned by +90 degrees), relative to the box.
    """

    NONE = 0
    STICK = 1
    SLIDE_POS = 2
    SLIDE_NEG = 3

    @property
    def label(self) -> str:
        """The mode's name in lower case ('none', 'stick', 'slide_pos', 'slide_neg')."""
        return self.name.lower()


@dataclass(frozen=True, eq=False)
class PushTrajectory:
    """A pusher-box motion sampled at ``N`` times, validated when it is made.

    Row ``i`` holds the state (pusher and box) at ``times[i]`` and the pusher velocity,
    contact mode, face and forces of the interval that starts there; the last row closes
    the trajectory (by convention zero velocity and no contact, which a transcription's
    ``K`` intervals plus the final knot give). The arrays are read-only copies. Anything
    inconsistent raises ``InputError`` naming the first problem: wrong shapes, NaN or
    infinite values, times not strictly increasing, fewer than two samples, a mode or face
    that is not an integer code in range, or a face without contact (or the reverse).
    """

    times: np.ndarray             # (N,) s, strictly increasing
    pusher_xy: np.ndarray         # (N, 2) m, table frame
    box_pose: np.ndarray          # (N, 3) m, m, rad, table frame
    pusher_velocity: np.ndarray   # (N, 2) m/s over the interval from each sample
    face: np.ndarray              # (N,) int, NO_FACE or 0..3 (box frame)
    mode: np.ndarray              # (N,) int, ContactMode codes
    forces: np.ndarray | None = None   # (N, 2) (f_n, f_t) on the face, model units

    def __post_init__(self) -> None:
        times = _float_array('times', self.times, ndim=1)
        count = len(times)
        if count < 2:
            raise InputError(f'a push trajectory needs at least 2 samples, got {count}')
        _check_increasing(times)
        values = {
            'times': times,
            'pusher_xy': _rows('pusher_xy', self.pusher_xy, count, 2),
            'box_pose': _rows('box_pose', self.box_pose, count, 3),
            'pusher_velocity': _rows('pusher_velocity', self.pusher_velocity, count, 2),
            'face': _integer_codes('face', _rows('face', self.face, count, None), NO_FACE,
                                   FACE_COUNT - 1),
            'mode': _integer_codes('mode', _rows('mode', self.mode, count, None),
                                   int(min(ContactMode)), int(max(ContactMode))),
            'forces': None if self.forces is None else _rows('forces', self.forces, count, 2),
        }
        _check_contact_consistent(values['mode'], values['face'])
        for name, value in values.items():
            if value is not None:
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    @classmethod
    def from_intervals(cls, times, pusher_xy, box_pose, pusher_velocity, face, mode,
                       forces=None) -> 'PushTrajectory':
        """A trajectory from ``N`` states and ``N - 1`` per-interval controls and contacts
        (what a transcription gives); the last row is closed with zero velocity, no
        contact and zero forces."""
        def closed(values, last):
            values = np.asarray(values)
            return np.concatenate([values, np.asarray([last], dtype=values.dtype)])

        return cls(times=times, pusher_xy=pusher_xy, box_pose=box_pose,
                   pusher_velocity=closed(np.asarray(pusher_velocity, dtype=float), (0.0, 0.0)),
                   face=closed(face, NO_FACE), mode=closed(mode, ContactMode.NONE),
                   forces=None if forces is None
                   else closed(np.asarray(forces, dtype=float), (0.0, 0.0)))

    @property
    def in_contact(self) -> np.ndarray:
        """(N,) bool: the interval from each sample is in contact."""
        return self.mode != ContactMode.NONE

    @property
    def duration(self) -> float:
        """Time from the first sample to the last, s."""
        return float(self.times[-1] - self.times[0])

    def starting_at_zero(self) -> 'PushTrajectory':
        """The same motion with its times shifted to start at 0."""
        return replace(self, times=self.times - self.times[0])

    def contact_phases(self) -> list:
        """Contact phases as ``(t_start, t_end, face)``: maximal runs of intervals on one face.

        A row's contact lasts over the interval that starts at its time, so a phase ends
        where its last interval ends: at the time of the first row after the run (the last
        sample's time when the run reaches the end). Faces ``[-1, 1, 1, 1, -1]`` at 0.0,
        0.1, ..., 0.4 s are one phase on face 1 from 0.1 s to 0.4 s, not to 0.3 s (the
        time of the last row in contact, whose interval still pushes until 0.4 s).
        """
        phases = []
        row, count = 0, len(self.times)
        while row < count:
            face = int(self.face[row])
            if face == NO_FACE:
                row += 1
                continue
            end = row
            while end < count and self.face[end] == face:
                end += 1
            phases.append((float(self.times[row]), float(self.times[min(end, count - 1)]),
                           face))
            row = end
        return phases

    def resampled(self, samples, duration=None) -> 'PushTrajectory':
        """``samples`` samples at uniform times over this trajectory.

        States are interpolated linearly; the velocity of each new interval is the mean
        pusher velocity over it, so the samples obey ``p[i+1] = p[i] + u[i] dt``; contact,
        face, mode and forces are those in force at the middle of the new interval; the
        last sample is closed (zero velocity, no contact). With ``duration`` (s) the new
        samples are placed from 0 to ``duration`` instead (the same path retimed), and
        the velocities are those of the new timing.
        """
        if samples < 2:
            raise InputError(f'cannot resample a push trajectory to {samples} samples')
        at = np.linspace(self.times[0], self.times[-1], samples)
        times = at if duration is None else np.linspace(0.0, duration, samples)
        pusher = np.column_stack([np.interp(at, self.times, self.pusher_xy[:, i])
                                  for i in range(2)])
        box = np.column_stack([np.interp(at, self.times, self.box_pose[:, i])
                               for i in range(3)])
        velocity = np.zeros((samples, 2))
        velocity[:-1] = np.diff(pusher, axis=0) / np.diff(times)[:, None]
        middles = 0.5 * (at[:-1] + at[1:])
        rows = np.searchsorted(self.times, middles, side='right') - 1
        face = np.full(samples, NO_FACE, dtype=int)
        mode = np.full(samples, ContactMode.NONE, dtype=int)
        face[:-1] = self.face[rows]
        mode[:-1] = self.mode[rows]
        forces = None
        if self.forces is not None:
            forces = np.zeros((samples, 2))
            forces[:-1] = self.forces[rows]
        return PushTrajectory(times=times, pusher_xy=pusher, box_pose=box,
                              pusher_velocity=velocity, face=face, mode=mode, forces=forces)

    def to_joint_trajectory(self) -> 'JointTrajectoryLists':
        """The virtual-joint ``JointTrajectoryLists`` of this trajectory (forces are not
        sent)."""
        positions = np.column_stack([
            self.pusher_xy, self.box_pose, self.mode.astype(float), self.face.astype(float)])
        velocities = np.zeros_like(positions)
        velocities[:, PUSHER_X:PUSHER_Y + 1] = self.pusher_velocity
        return JointTrajectoryLists(
            joint_names=VIRTUAL_JOINT_NAMES,
            times=tuple(float(t) for t in self.times),
            positions=_as_tuples(positions),
            velocities=_as_tuples(velocities))

    @classmethod
    def from_joint_trajectory(cls, lists, min_points=2) -> 'PushTrajectory':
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
        return cls(times=times,
                   pusher_xy=positions[:, PUSHER_X:PUSHER_Y + 1],
                   box_pose=positions[:, BOX_X:BOX_YAW + 1],
                   pusher_velocity=velocities[:, PUSHER_X:PUSHER_Y + 1],
                   face=positions[:, CONTACT_FACE],
                   mode=positions[:, CONTACT_MODE])



@dataclass(frozen=True)
class JointTrajectoryLists:
    """What a trajectory_msgs/JointTrajectory holds, as plain Python values."""

    joint_names: tuple          # str per joint
    times: tuple                # s, time_from_start of each point
    positions: tuple            # one tuple of floats per point, in joint_names order
    velocities: tuple           # same shape as positions; () when the message has none


def arm_joint_trajectory(joint_names, times, positions, velocities) -> JointTrajectoryLists:
    """The ``JointTrajectoryLists`` of an arm motion given as arrays (one row per point)."""
    lists = JointTrajectoryLists(
        joint_names=tuple(str(name) for name in joint_names),
        times=tuple(float(t) for t in np.asarray(times, dtype=float)),
        positions=_as_tuples(np.asarray(positions, dtype=float)),
        velocities=_as_tuples(np.asarray(velocities, dtype=float)))
    joint_trajectory_arrays(lists, known_names=None, min_points=1)
    return lists


def joint_trajectory_arrays(lists, known_names=None, min_points=1) -> tuple:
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
    finite = np.isfinite(array)
    if not finite.all():
        bad = np.argwhere(~finite)
        raise InputError(f'{what} holds a NaN or infinite value at index '
                         f'{tuple(int(i) for i in bad[0])}')


def _check_increasing(times):
    steps = np.diff(times)
    if np.any(steps <= 0.0):
        index = int(np.argmax(steps <= 0.0)) + 1
        raise InputError(f'times are not strictly increasing at point {index} '
                         f'({times[index - 1]:g} s then {times[index]:g} s)')


def _rows(what, values, count, width):
    """``values`` as a float array of ``count`` rows of ``width`` (``None``: scalars)."""
    array = _float_array(what, values, ndim=1 if width is None else 2)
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
    wrong = (mode != ContactMode.NONE) != (face != NO_FACE)
    if np.any(wrong):
        index = int(np.argmax(wrong))
        raise InputError(f'sample {index} has contact mode {ContactMode(mode[index]).label!r} '
                         f'with face {face[index]}: a face is given exactly when in contact')


def _as_tuples(matrix):
    return tuple(map(tuple, matrix.tolist()))
