"""rosbag2 access through rosbags: joystick sessions read with validation, and a writer.

A joystick session is a rosbag2 (a directory with ``metadata.yaml`` and one ``.mcap`` or
``.db3`` file, or such a storage file alone) holding one ``sensor_msgs/msg/Joy`` topic,
CDR-serialised, with the time of receipt as each message's bag timestamp. Reading
accepts every metadata version that ``ros2 bag`` of Humble to Jazzy writes (rosbags parses
versions up to 9); writing produces version 9, as Jazzy does, and ``write_jazzy_metadata``
then makes ``metadata.yaml`` what ``ros2 bag record`` on Jazzy writes: ``ros_distro:
jazzy``, ``custom_data: {}`` and each topic's ``offered_qos_profiles`` (the publishers'
QoS, as rosbag2's version-9 YAML spells them: policy names in lower case, durations as
``{sec, nsec}``).
"""

from dataclasses import dataclass
import os
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import get_typestore, Stores
import yaml

from joystick_bridge.bag_recovery import recover_messages, RecoveryError
from joystick_bridge.errors import BagError, ParameterError

JOY_TYPE = 'sensor_msgs/msg/Joy'
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
_STORAGE_SUFFIXES = ('.mcap', '.db3')
_WRITER_VERSION = 9  # rosbag2 metadata version of Jazzy
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
ROS_DISTRO = 'jazzy'


@dataclass(frozen=True)
class JoySample:
    """One recorded /joy message."""

    timestamp_ns: int  # bag timestamp: when the recorder received it, ns since the epoch
    stamp_ns: int  # header.stamp, ns
    frame_id: str
    axes: tuple[float, ...]
    buttons: tuple[int, ...]


@dataclass(frozen=True)
class JoySession:
    """The Joy messages of one topic of a bag, in bag-timestamp order."""

    path: str
    topic: str
    samples: tuple[JoySample, ...]
    recovered: str = ''  # one line when the bag was damaged and its remains were read

    @property
    def duration_s(self) -> float:
        """Seconds from the first sample's bag timestamp to the last one's."""
        return (self.samples[-1].timestamp_ns - self.samples[0].timestamp_ns) * 1e-9


def read_joy_session(path, topic='') -> JoySession:
    """Read the Joy topic ``topic`` (default: the only Joy topic) of the bag at ``path``.

    Raises BagError with one line for a missing path, something that is not a bag, a
    truncated or corrupt storage file, a bag without (or with several) Joy topics, a
    topic that is absent or of another type, and a topic without messages.
    """
    bag_path = _existing_bag_path(path)
    storage_file = _unfinished_storage_file(bag_path)
    if storage_file is not None:
        return _recovered_session(path, storage_file, topic, 'it has no metadata.yaml')
    try:
        with Reader(bag_path) as reader:
            topics = {name: info.msgtype for name, info in reader.topics.items()}
            chosen = _choose_joy_topic(path, topics, topic)
            connections = [c for c in reader.connections if c.topic == chosen]
            samples = [_decode_sample(path, chosen, index, timestamp, data)
                       for index, (_, timestamp, data)
                       in enumerate(reader.messages(connections=connections))]
    except BagError:
        raise
    except (ReaderError, OSError, ValueError, KeyError, TypeError, AssertionError,
            RecursionError) as error:
        reason = f'bag {path} is truncated or corrupt: {_one_line(error)}'
        storage_files = _storage_files(bag_path)
        if len(storage_files) == 1:
            try:
                return _recovered_session(path, storage_files[0], topic,
                                          f'it cannot be read as it is ({_one_line(error)})')
            except BagError:
                pass
        raise BagError(reason) from None
    except Exception as error:  # noqa: BLE001 - storage libraries raise their own types
        raise BagError(f'bag {path} cannot be read: {type(error).__name__}: '
                       f'{_one_line(error)}') from None
    if not samples:
        raise BagError(f'topic {chosen} in bag {path} has no messages')
    samples.sort(key=lambda sample: sample.timestamp_ns)
    return JoySession(str(path), chosen, tuple(samples))


def serialize_joy(sample) -> bytes:
    """CDR bytes of a sensor_msgs/msg/Joy holding ``sample`` (for writing bags)."""
    joy_class = TYPESTORE.types[JOY_TYPE]
    header_class = TYPESTORE.types['std_msgs/msg/Header']
    time_class = TYPESTORE.types['builtin_interfaces/msg/Time']
    seconds, nanoseconds = divmod(sample.stamp_ns, 1_000_000_000)
    message = joy_class(
        header=header_class(stamp=time_class(sec=seconds, nanosec=nanoseconds),
                            frame_id=sample.frame_id),
        axes=np.asarray(sample.axes, dtype=np.float32),
        buttons=np.asarray(sample.buttons, dtype=np.int32))
    return bytes(TYPESTORE.serialize_cdr(message, JOY_TYPE))


class BagWriter:
    """A rosbag2 being recorded; ``close()`` finalises it (index and metadata.yaml).

    ``flush()`` makes everything written so far survive a crash of the process or of the
    machine, as rosbag2's ``resilient`` storage preset does: sqlite3 runs in WAL mode and
    commits at each flush; mcap closes its pending chunk and syncs the file. A bag whose
    writer died between flushes has no footer, index or metadata.yaml, and
    ``read_joy_session`` recovers its complete chunks or rows.
    """

    def __init__(self, path, storage='mcap'):
        if storage not in STORAGES:
            raise ParameterError(f'storage must be one of {sorted(STORAGES)}, got {storage!r}')
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'output {self.path} exists already; choose a new name')
        self.storage = storage
        self._writer = Writer(self.path, version=_WRITER_VERSION,
                              storage_plugin=STORAGES[storage])
        try:
            self._writer.open()
        except (WriterError, OSError) as error:
            raise BagError(f'cannot create bag {self.path}: {_one_line(error)}') from None
        if storage == 'sqlite3':
            connection = self._writer.storage.conn
            connection.execute('PRAGMA journal_mode=WAL')
            connection.execute('PRAGMA synchronous=NORMAL')
        self._connections = {}
        self.message_counts = {}  # topic -> messages written

    def add_topic(self, topic, msgtype, offered_qos_profiles=()) -> None:
        """Register a topic of a type the Jazzy type store knows; BagError otherwise.

        ``offered_qos_profiles``: its publishers' entries (``qos_profile_entry``), stored
        with the topic in the storage file, where readers match them against metadata.yaml.
        """
        if msgtype not in TYPESTORE.types:
            raise BagError(f'cannot record {topic}: type {msgtype} is not in the Jazzy '
                           'type store of rosbags')
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=TYPESTORE,
            offered_qos_profiles=parse_qos(list(offered_qos_profiles)))
        self.message_counts[topic] = 0

    def has_topic(self, topic) -> bool:
        """Whether the bag has a connection for topic (add_topic was called)."""
        return topic in self._connections

    def write(self, topic, timestamp_ns, data) -> None:
        """Append one CDR-serialised message received at ``timestamp_ns``."""
        try:
            self._writer.write(self._connections[topic], timestamp_ns, data)
        except Exception as error:  # noqa: BLE001 - OSError, sqlite3 errors alike
            raise BagError(f'bag {self.path}: {_storage_error(error)}') from None
        self.message_counts[topic] += 1

    def flush(self) -> None:
        """Put every message written so far on the disk; BagError (one line) if it fails."""
        if self._writer is None:
            return
        storage = self._writer.storage
        try:
            if self.storage == 'sqlite3':
                storage.conn.commit()
            else:
                if storage.chunk.msgs:
                    storage.close_chunk()
                storage.bio.flush()
                os.fsync(storage.bio.fileno())
        except (OSError, WriterError) as error:
            raise BagError(f'bag {self.path}: {_storage_error(error)}') from None
        except Exception as error:  # noqa: BLE001 - sqlite3 raises its own error types
            raise BagError(f'bag {self.path}: {_storage_error(error)}') from None

    def close(self) -> None:
        """Finish the bag (metadata written); calling it again does nothing."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()

    def abandon(self) -> None:
        """Stop writing without finalising (after a write error): what was flushed stays."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            try:
                if self.storage == 'sqlite3':
                    writer.storage.conn.close()
                else:
                    writer.storage.bio.close()
            except Exception:  # noqa: BLE001, S110 - the disk already refused us
                pass


def _storage_error(error):
    if getattr(error, 'errno', None) == 28 or 'full' in str(error).lower():
        return 'the disk is full'
    return _one_line(error)


def _storage_files(bag_path):
    if bag_path.is_dir():
        return sorted(p for p in bag_path.iterdir() if p.suffix in _STORAGE_SUFFIXES)
    return [bag_path] if bag_path.suffix in _STORAGE_SUFFIXES else []


def _unfinished_storage_file(bag_path):
    """The one storage file of a bag directory without metadata.yaml, else None."""
    if not bag_path.is_dir() or (bag_path / 'metadata.yaml').is_file():
        return None
    files = _storage_files(bag_path)
    return files[0] if len(files) == 1 else None


def _recovered_session(path, storage_file, topic, why):
    """The Joy session of a bag whose writer died, read as ``ros2 bag reindex`` would."""
    try:
        remains = recover_messages(storage_file)
    except (RecoveryError, OSError) as error:
        raise BagError(f'bag {path} is truncated or corrupt: {_one_line(error)}') from None
    chosen = _choose_joy_topic(path, remains.topics, topic)
    samples = [_decode_sample(path, chosen, index, stamp, data) for index, (_, stamp, data)
               in enumerate(m for m in remains.messages if m[0] == chosen)]
    if not samples:
        raise BagError(f'topic {chosen} in bag {path} has no complete messages')
    note = (f'bag {path} was not closed ({why}): recovered {len(samples)} complete '
            f'messages of {chosen} from {Path(storage_file).name}, as ros2 bag reindex would')
    return JoySession(str(path), chosen, tuple(samples), recovered=note)


def qos_profile_entry(history: str, depth: int, reliability: str, durability: str,
                      deadline_ns: int, lifespan_ns: int, liveliness: str,
                      liveliness_lease_duration_ns: int,
                      avoid_ros_namespace_conventions: bool = False) -> dict:
    """One ``offered_qos_profiles`` entry as rosbag2 (metadata version 9) writes it.

    Policies are rmw's names (``keep_last``, ``reliable``, ``transient_local``,
    ``automatic``, ...); durations in ns become ``{sec, nsec}`` (rmw's infinity,
    2^63 - 1 ns, is ``{sec: 9223372036, nsec: 854775807}``).
    """
    def seconds(nanoseconds):
        sec, nsec = divmod(int(nanoseconds), 1_000_000_000)
        return {'sec': sec, 'nsec': nsec}

    return {'history': history, 'depth': int(depth), 'reliability': reliability,
            'durability': durability, 'deadline': seconds(deadline_ns),
            'lifespan': seconds(lifespan_ns), 'liveliness': liveliness,
            'liveliness_lease_duration': seconds(liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions)}


def write_jazzy_metadata(bag_path, offered_qos_profiles: dict) -> None:
    """Rewrite a closed bag's metadata.yaml as rosbag2 on Jazzy writes it.

    ``offered_qos_profiles`` maps a topic to its publishers' entries
    (``qos_profile_entry``); topics it does not name keep what they have. The file is
    replaced atomically, so a reader sees the old or the new one, never half of one.
    """
    path = Path(bag_path) / 'metadata.yaml'
    document = yaml.safe_load(path.read_text())
    info = document['rosbag2_bagfile_information']
    info['ros_distro'] = ROS_DISTRO
    if not info.get('custom_data'):
        info['custom_data'] = {}
    for topic in info.get('topics_with_message_count', []):
        metadata = topic['topic_metadata']
        metadata['offered_qos_profiles'] = list(offered_qos_profiles.get(
            metadata['name'], metadata.get('offered_qos_profiles') or []))
    temporary = path.with_name('metadata.yaml.tmp')
    temporary.write_text(yaml.safe_dump(document, default_flow_style=False, sort_keys=False))
    os.replace(temporary, path)


def _existing_bag_path(path):
    bag_path = Path(path)
    if not bag_path.exists():
        raise BagError(f'bag {path} does not exist')
    if bag_path.is_dir():
        if not (bag_path / 'metadata.yaml').is_file() and not _storage_files(bag_path):
            raise BagError(f'{path} is not a rosbag2 directory (it has no metadata.yaml)')
        return bag_path
    if bag_path.suffix not in _STORAGE_SUFFIXES:
        raise BagError(f'{path} is not a rosbag2 (expected a directory with metadata.yaml, '
                       'or a .mcap or .db3 file)')
    return bag_path


def _choose_joy_topic(path, topics, topic):
    listed = ', '.join(f'{name} ({msgtype})' for name, msgtype in sorted(topics.items())) \
        or 'none'
    if topic:
        if topic not in topics:
            raise BagError(f'bag {path} has no topic {topic}; its topics: {listed}')
        if topics[topic] != JOY_TYPE:
            raise BagError(f'topic {topic} in bag {path} is {topics[topic]}, not {JOY_TYPE}')
        return topic
    joy_topics = sorted(name for name, msgtype in topics.items() if msgtype == JOY_TYPE)
    if not joy_topics:
        raise BagError(f'bag {path} has no {JOY_TYPE} topic; its topics: {listed}')
    if len(joy_topics) > 1:
        raise BagError(f'bag {path} has several {JOY_TYPE} topics ({", ".join(joy_topics)}); '
                       'choose one with the topic parameter')
    return joy_topics[0]


def _decode_sample(path, topic, index, timestamp, data):
    try:
        message = TYPESTORE.deserialize_cdr(data, JOY_TYPE)
    except Exception as error:  # noqa: BLE001 - the CDR decoder raises several types
        raise BagError(f'message {index} on {topic} in bag {path} is not a valid Joy: '
                       f'{_one_line(error)}') from None
    stamp = message.header.stamp
    return JoySample(
        timestamp_ns=int(timestamp),
        stamp_ns=int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec),
        frame_id=message.header.frame_id,
        axes=tuple(float(value) for value in message.axes),
        buttons=tuple(int(value) for value in message.buttons))


def _one_line(error):
    text = ' '.join(str(error).split())
    return text or type(error).__name__
