"""The heuristic model H of the pushing interface: a joystick drives a virtual pusher.

As in the paper's interface, the axes set the virtual pusher's velocity. With the
trigger held the pusher holds contact with the face it is on (it snaps onto a face
within ``capture_distance``, cannot pull away from it, and moves the box through the
same quasi-static model the planner plans with, sticking or sliding); released, it
moves freely and never overlaps the box. The pusher stays inside the scenario's
workspace. Each fixed-rate update records one sample of x_H, u_H, z_H.

Sessions are rosbag2 recordings of ``/joy`` (``sensor_msgs/msg/Joy``), mcap or sqlite3,
as ``joy_record`` writes them; message times are the bag's receive times.
"""

import copy
from dataclasses import dataclass
import logging
import math
from pathlib import Path

import numpy as np

from shared_autonomy_planner.errors import ScenarioError, SessionError
from shared_autonomy_planner.heuristics.demonstration import (  # noqa: F401 - re-exported
    load_demonstration,
    save_demonstration,
)
from shared_autonomy_planner.problems.pushing.physics import (
    face_gaps,
    FACE_NORMALS,
    project_out_of_box,
    push_step,
    PushParams,
    rotation,
    touching_face,
)
from shared_autonomy_planner.scenario_io import load_yaml_mapping
from shared_autonomy_planner.trajectories import ContactMode, NO_FACE, PushTrajectory

JOY_TOPIC = '/joy'
JOY_TYPE = 'sensor_msgs/msg/Joy'


@dataclass(frozen=True)
class JoyMapping:
    """Which axes and buttons do what (the key_joy layout) and how fast the pusher moves."""

    axis_y: int = 0                  # +1 moves the pusher +y (left)
    axis_x: int = 1                  # +1 moves the pusher +x (forward)
    axis_rotation: int = 2           # reserved
    trigger_button: int = 0          # held: pusher in contact
    end_button: int = 1              # pressed: demonstration finished
    speed: float | None = None       # m/s at full deflection; None: the scenario's max speed
    rate_hz: float = 50.0            # fixed update rate of the heuristic model, Hz
    capture_distance: float = 0.02   # m: the trigger snaps the pusher onto a face this near
    idle_threshold: float = 0.05     # axis value below which the stick counts as centred

    def __post_init__(self):
        if self.rate_hz <= 0.0 or not math.isfinite(self.rate_hz):
            raise SessionError(f'joystick rate_hz must be positive, got {self.rate_hz}')
        if self.speed is not None and not self.speed > 0.0:
            raise SessionError(f'joystick speed must be positive, got {self.speed}')
        if self.capture_distance < 0.0:
            raise SessionError('joystick capture_distance must not be negative')
        indices = (self.axis_x, self.axis_y, self.trigger_button, self.end_button)
        if min(indices) < 0:
            raise SessionError('joystick axis and button indices must not be negative')

    @property
    def min_axes(self) -> int:
        return max(self.axis_x, self.axis_y) + 1

    @property
    def min_buttons(self) -> int:
        return max(self.trigger_button, self.end_button) + 1


class JoystickHeuristic:
    """Virtual pusher and box driven by /joy values at a fixed rate; records x_H, u_H, z_H.

    Recording starts at the first update with a deflected stick or a pressed button, so a
    pause before the operator starts does not count as part of the demonstration.
    """

    def __init__(self, scenario, mapping=None, params=None):
        self.scenario = scenario
        self.mapping = mapping = mapping or JoyMapping()
        self.params = params or PushParams.from_scenario(scenario)
        self.speed = mapping.speed if mapping.speed is not None else scenario.pusher.max_speed
        self.box_pose = np.array(scenario.box.start, dtype=float)
        self.pusher_xy = np.array(scenario.pusher.start, dtype=float)
        self.finished = False
        self.trigger_pressed_ever = False
        self._held_face = None
        self._last_time = None
        self._start_time = None
        self._rows = []

    @property
    def held_face(self) -> int | None:
        """The face the pusher holds contact with, or None."""
        return self._held_face

    def forked(self) -> 'JoystickHeuristic':
        """A copy that can be stepped on (a live preview running ahead) leaving this one be."""
        fork = copy.copy(self)
        fork.box_pose, fork.pusher_xy = self.box_pose.copy(), self.pusher_xy.copy()
        fork._rows = list(self._rows)
        return fork

    def step(self, axes, buttons, t) -> None:
        """Advance from the previous update to time ``t`` (s) with these /joy values."""
        if self.finished:
            return
        axes, buttons = self._validated(axes, buttons)
        velocity = self.speed * np.array([axes[self.mapping.axis_x], axes[self.mapping.axis_y]])
        norm = float(np.linalg.norm(velocity))
        if norm > self.speed:
            velocity *= self.speed / norm
        trigger = bool(buttons[self.mapping.trigger_button])
        ended = bool(buttons[self.mapping.end_button])
        active = norm >= self.mapping.idle_threshold * self.speed or trigger or ended
        if self._start_time is None and not active:
            self._last_time = t
            return
        if self._start_time is None:
            self._start_time = self._last_time if self._last_time is not None else t
            self._last_time = self._start_time
        dt = t - self._last_time
        if dt < 0.0:
            raise SessionError(f'joystick update times go backwards ({t} after '
                               f'{self._last_time})')
        if dt > 0.0:
            self._advance(velocity, trigger, dt)
            self._last_time = t
        if ended:
            self._close()

    def _validated(self, axes, buttons):
        if len(axes) < self.mapping.min_axes or len(buttons) < self.mapping.min_buttons:
            raise SessionError(f'joystick message has {len(axes)} axes and {len(buttons)} '
                               f'buttons; the mapping needs {self.mapping.min_axes} and '
                               f'{self.mapping.min_buttons}')
        axes = np.asarray(axes, dtype=float)
        if not np.all(np.isfinite(axes)):
            raise SessionError('joystick axes hold NaN or infinite values')
        return np.clip(axes, -1.0, 1.0), buttons

    def _advance(self, velocity, trigger, dt):
        velocity = self._kept_in_workspace(velocity, dt)
        if trigger:
            self.trigger_pressed_ever = True
            if self._held_face is None:
                self._held_face = self._capture()
        else:
            self._held_face = None
        face, mode = NO_FACE, ContactMode.NONE
        if self._held_face is not None:
            frame = rotation(self.box_pose[2])
            normal = frame @ FACE_NORMALS[self._held_face]
            outward = float(velocity @ normal)
            if outward > 0.0:   # holding contact: the pusher cannot leave the face
                velocity = velocity - outward * normal
            result = push_step(self.box_pose, self.pusher_xy, velocity, dt, self.params)
            face = self._held_face
            mode = result.mode if result.in_contact else ContactMode.STICK
            self._record(velocity, face, mode)
            self.box_pose, self.pusher_xy = result.box_pose, result.pusher_xy
            if touching_face(self.box_pose, self.pusher_xy, self.params) != self._held_face:
                self._held_face = None   # slid off the end of the face
        else:
            self._record(velocity, face, mode)
            self.pusher_xy = project_out_of_box(self.box_pose, self.pusher_xy + dt * velocity,
                                                self.params)

    def _kept_in_workspace(self, velocity, dt):
        workspace = self.scenario.workspace
        target = np.clip(self.pusher_xy + dt * velocity, workspace.lower, workspace.upper)
        return (target - self.pusher_xy) / dt

    def _capture(self):
        """Snap the pusher onto the nearest face within the capture distance."""
        gaps, coordinates = face_gaps(self.box_pose, self.pusher_xy, self.params)
        candidates = [face for face in range(4)
                      if abs(coordinates[face]) <= self.params.face_half_width(face)
                      and -self.params.contact_tolerance <= gaps[face]
                      <= self.mapping.capture_distance]
        if not candidates:
            return None
        face = min(candidates, key=lambda f: gaps[f])
        frame = rotation(self.box_pose[2])
        self.pusher_xy = self.pusher_xy - gaps[face] * (frame @ FACE_NORMALS[face])
        return face

    def _record(self, velocity, face, mode):
        self._rows.append((self._last_time - self._start_time, self.pusher_xy.copy(),
                           self.box_pose.copy(), np.array(velocity, dtype=float), face, mode))

    def _close(self):
        if self._rows:
            self._rows.append((self._last_time - self._start_time, self.pusher_xy.copy(),
                               self.box_pose.copy(), np.zeros(2), NO_FACE,
                               ContactMode.NONE))
        self.finished = True

    def demonstration(self) -> PushTrajectory:
        """The recorded demonstration (closing it if the end button was never pressed)."""
        rows = list(self._rows)
        if not self.finished and rows:
            rows.append((self._last_time - self._start_time, self.pusher_xy.copy(),
                         self.box_pose.copy(), np.zeros(2), NO_FACE, ContactMode.NONE))
        # updates of zero length would give repeated times; keep the first of each
        times = np.array([row[0] for row in rows])
        keep = np.concatenate([[True], np.diff(times) > 0.0]) if len(rows) else []
        rows = [row for row, kept in zip(rows, keep, strict=True) if kept]
        if len(rows) < 2:
            raise SessionError('the session is too short to give a demonstration')
        return PushTrajectory(
            times=np.array([row[0] for row in rows]),
            pusher_xy=np.array([row[1] for row in rows]),
            box_pose=np.array([row[2] for row in rows]),
            pusher_velocity=np.array([row[3] for row in rows]),
            face=np.array([row[4] for row in rows], dtype=int),
            mode=np.array([row[5] for row in rows], dtype=int))


def is_idle_input(axes, buttons, mapping) -> bool:
    """Whether a /joy sample is a joystick at rest: the stick inside ``idle_threshold`` and
    neither the trigger nor the end button pressed. Such samples start no demonstration."""
    stick = math.hypot(float(axes[mapping.axis_x]), float(axes[mapping.axis_y]))
    return (stick < mapping.idle_threshold and not buttons[mapping.trigger_button]
            and not buttons[mapping.end_button])


def demonstration_from_joy_samples(samples, scenario, mapping=None) -> PushTrajectory:
    """Replay ``(t_seconds, axes, buttons)`` samples through the heuristic model.

    The model updates at ``mapping.rate_hz`` with the latest sample (zero-order hold, as
    the ``heuristic_model`` node does with /joy), from the last idle sample before the
    first one that is not (``is_idle_input``; the model's recording starts at the update
    before the first input) until the end button or the last sample.
    """
    if not samples:
        raise SessionError('the session holds no /joy messages')
    times = [float(sample[0]) for sample in samples]
    if any(later < earlier for earlier, later in zip(times[:-1], times[1:], strict=True)):
        raise SessionError("the session's /joy times are not in order")
    heuristic = JoystickHeuristic(scenario, mapping)
    valid = [heuristic.mapping.min_axes <= len(axes) and heuristic.mapping.min_buttons
             <= len(buttons) for _, axes, buttons in samples]
    # a malformed sample is not idle: the model refuses it where it stands
    first = next((index for index, (_, axes, buttons) in enumerate(samples) if not valid[index]
                  or not is_idle_input(axes, buttons, heuristic.mapping)), None)
    if first is None:
        raise SessionError('the session holds only idle /joy (stick centred, no button): '
                           'nothing was demonstrated')
    first = max(first - 1, 0)
    samples, times = samples[first:], times[first:]
    period = 1.0 / heuristic.mapping.rate_hz
    start, end = times[0], times[-1]
    index = 0
    tick = 0
    while not heuristic.finished:
        t = start + tick * period
        if t > end + 1e-9:
            break
        while index + 1 < len(samples) and times[index + 1] <= t + 1e-9:
            index += 1
        _, axes, buttons = samples[index]
        heuristic.step(axes, buttons, t - start)
        tick += 1
    if not heuristic.trigger_pressed_ever:
        raise SessionError('the session has no trigger presses: the pusher never holds '
                           'contact with the box')
    return heuristic.demonstration()


def read_joy_samples(bag_path, topic=None, report=None) -> list[tuple[float, tuple, tuple]]:
    """``(t_seconds, axes, buttons)`` of every Joy message in a rosbag2 (mcap or sqlite3).

    The core's reader of sessions (joystick_bridge, which stands alone, has its own
    ``read_joy_session`` returning a ``JoySession`` with stamps).

    ``t_seconds`` is the bag's receive time relative to the first message. ``topic``
    defaults to the bag's only ``sensor_msgs/msg/Joy`` topic. A bag whose writer died (no
    ``metadata.yaml``; an mcap without footer or summary; a sqlite3 file with a WAL or a
    journal) is read as it is: its complete chunks or committed rows, as ``ros2 bag
    reindex`` would, and ``report`` (default: a warning of this module's logger) is given
    one line saying so. SessionError (one line) for anything else that cannot be read.
    """
    path = Path(bag_path)
    directory = path.parent if path.is_file() and path.suffix in _STORAGE_SUFFIXES else path
    if not directory.is_dir():
        raise SessionError(f'{bag_path}: not a rosbag2 directory or storage file')
    storage_files = ([path] if path.is_file() else
                     sorted(p for p in directory.iterdir() if p.suffix in _STORAGE_SUFFIXES))
    if not (directory / 'metadata.yaml').is_file():
        if len(storage_files) != 1:
            raise SessionError(f'{bag_path}: not a rosbag2 directory (no metadata.yaml'
                               + (f' and {len(storage_files)} storage files)'
                                  if storage_files else ')'))
        return _recovered_joy_samples(bag_path, storage_files[0], topic,
                                      'it has no metadata.yaml', report)
    try:
        load_yaml_mapping(directory / 'metadata.yaml')   # one line for garbage or nesting
    except ScenarioError as error:
        why = str(error).removeprefix(f'{directory / "metadata.yaml"}: ')
        raise SessionError(f'{bag_path}: unusable metadata.yaml: {why}') from None
    try:
        samples = _read_closed_bag(bag_path, directory, topic)
    except _UnreadableBagError as error:
        if len(storage_files) == 1:
            try:
                return _recovered_joy_samples(
                    bag_path, storage_files[0], topic,
                    f'it cannot be read as it is ({error})', report)
            except SessionError:
                pass
        raise SessionError(f'{bag_path}: unreadable bag ({error})') from None
    first = samples[0][0]
    return [((stamp - first) * 1e-9, axes, buttons) for stamp, axes, buttons in samples]


_STORAGE_SUFFIXES = ('.mcap', '.db3')


class _UnreadableBagError(Exception):
    """rosbags could not read a bag with a metadata.yaml (the message says why)."""


def _read_closed_bag(bag_path, directory, topic):
    """``(bag time ns, axes, buttons)`` of the Joy topic, read by rosbags' AnyReader."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import get_typestore, Stores

    try:
        with AnyReader([directory],
                       default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            joy = [c for c in reader.connections if c.msgtype == JOY_TYPE
                   and (topic is None or c.topic == topic)]
            _chosen_joy_topic(bag_path, {c.topic for c in joy}, topic)
            samples = []
            for connection, timestamp, data in reader.messages(connections=joy):
                message = reader.deserialize(data, connection.msgtype)
                samples.append((timestamp, tuple(float(a) for a in message.axes),
                                tuple(int(b) for b in message.buttons)))
    except SessionError:
        raise
    except (AnyReaderError, KeyError, TypeError, ValueError, RecursionError,
            OSError) as error:
        raise _UnreadableBagError(' '.join(str(error).split()) or type(error).__name__) from None
    if not samples:
        raise SessionError(f'{bag_path}: the Joy topic holds no messages')
    return samples


def _chosen_joy_topic(bag_path, joy_topics, topic):
    """The one Joy topic among ``joy_topics`` (named ``topic`` if given); SessionError."""
    if not joy_topics:
        raise SessionError(f'{bag_path}: no {JOY_TYPE} topic'
                           + (f' named {topic}' if topic else ''))
    if len(joy_topics) > 1:
        raise SessionError(f'{bag_path}: several Joy topics {sorted(joy_topics)}; name one')
    return next(iter(joy_topics))


def _recovered_joy_samples(bag_path, storage_file, topic, why, report):
    """The Joy samples of a bag whose writer died, read as ``ros2 bag reindex`` would."""
    from rosbags.typesys import get_typestore, Stores

    from shared_autonomy_planner.bag_recovery import recover_messages, RecoveryError

    try:
        remains = recover_messages(storage_file)
    except (RecoveryError, OSError) as error:
        text = ' '.join(str(error).split()) or type(error).__name__
        raise SessionError(f'{bag_path}: truncated or corrupt bag ({text})') from None
    if not remains.messages:
        raise SessionError(f'{bag_path}: truncated or corrupt bag ({Path(storage_file).name} '
                           'holds no complete message)')
    chosen = _chosen_joy_topic(bag_path, {name for name, msgtype in remains.topics.items()
                                          if msgtype == JOY_TYPE
                                          and (topic is None or name == topic)}, topic)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    samples = []
    for index, (name, stamp, data) in enumerate(m for m in remains.messages
                                                 if m[0] == chosen):
        try:
            message = typestore.deserialize_cdr(data, JOY_TYPE)
        except Exception as error:  # noqa: BLE001 - the CDR decoder raises several types
            raise SessionError(f'{bag_path}: message {index} on {name} is not a valid Joy '
                               f'({" ".join(str(error).split()) or type(error).__name__})'
                               ) from None
        samples.append((stamp, tuple(float(a) for a in message.axes),
                        tuple(int(b) for b in message.buttons)))
    if not samples:
        raise SessionError(f'{bag_path}: the Joy topic {chosen} holds no complete messages')
    note = (f'bag {bag_path} was not closed ({why}): recovered {len(samples)} complete '
            f'messages of {chosen} from {Path(storage_file).name}, as ros2 bag reindex would')
    (report or logging.getLogger(__name__).warning)(note)
    first = samples[0][0]
    return [((stamp - first) * 1e-9, axes, buttons) for stamp, axes, buttons in samples]


def write_joy_session(bag_path, samples, start_ns=1_700_000_000_000_000_000,
                      storage='mcap') -> None:
    """Write ``(t_seconds, axes, buttons)`` samples as a rosbag2 of /joy, as joy_record does.

    Messages are stamped (header and bag time) at ``start_ns + t``, frame_id "joy".
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    typestore = get_typestore(Stores.ROS2_JAZZY)
    joy_class = typestore.types[JOY_TYPE]
    header_class = typestore.types['std_msgs/msg/Header']
    time_class = typestore.types['builtin_interfaces/msg/Time']
    plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
    with Writer(Path(bag_path), version=9, storage_plugin=plugin) as writer:
        connection = writer.add_connection(JOY_TOPIC, JOY_TYPE, typestore=typestore)
        for t, axes, buttons in samples:
            stamp = start_ns + round(t * 1e9)
            message = joy_class(
                header=header_class(stamp=time_class(sec=stamp // 1_000_000_000,
                                                     nanosec=stamp % 1_000_000_000),
                                    frame_id='joy'),
                axes=np.asarray(axes, dtype=np.float32),
                buttons=np.asarray(buttons, dtype=np.int32))
            writer.write(connection, stamp, typestore.serialize_cdr(message, JOY_TYPE))
