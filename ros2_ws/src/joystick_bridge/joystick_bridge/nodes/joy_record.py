"""joy_record: /joy (and the topics in ``topics``) recorded to a rosbag2 through rosbags.

Like ``ros2 bag record -o <output>``: messages are written as received (CDR, bag
timestamp = time of receipt). SIGINT or SIGTERM ends the spin and the bag is closed
(index and metadata.yaml written) before the process exits. Every ``_FLUSH_PERIOD`` the
bag is put on the disk (sqlite3 in WAL mode commits, mcap closes its chunk), so a
SIGKILL or a power loss costs at most the last period's messages; joy_replay and
``sa-plan --session`` recover the rest. When the disk refuses a write (full disk) the
recorder says so at once, stops writing, leaves what it flushed readable and exits 1.
"""

from datetime import datetime
import importlib
import sys

from rclpy.exceptions import InvalidTopicNameException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.task import Future

from joystick_bridge.bag_io import (
    BagWriter,
    JOY_TYPE,
    qos_profile_entry,
    TYPESTORE,
    write_jazzy_metadata,
)
from joystick_bridge.errors import BagError, ParameterError
from joystick_bridge.nodes.lifecycle import run
from joystick_bridge.nodes.parameters import declare_all, STRING_ARRAY

_QUEUE_DEPTH = 1000  # messages buffered per topic, so that 1 kHz bursts are not dropped
_DISCOVERY_PERIOD = 0.5  # s between looks at the graph for the types of extra topics
_FLUSH_PERIOD = 0.5  # s between flushes: a crash loses at most this much plus one flush
EXIT_WRITE_FAILED = 1


def default_output_name(now=None) -> str:
    """Like ros2 bag's rosbag2_YYYY_MM_DD-HH_MM_SS, in the working directory."""
    return (now or datetime.now()).strftime('joy_%Y_%m_%d-%H_%M_%S')


PARAMETERS = {
    'output': ('', 'rosbag2 directory to create; empty: joy_YYYY_MM_DD-HH_MM_SS here'),
    'storage': ('mcap', 'storage plugin: mcap or sqlite3'),
    'topics': ((), 'topics recorded besides /joy', STRING_ARRAY),
}


class JoyRecord(Node):
    def __init__(self, **kwargs):
        super().__init__('joy_record', **kwargs)
        values = declare_all(self, PARAMETERS)
        output, storage, extra = values['output'], values['storage'], values['topics']
        joy_topic = self.resolve_topic_name('joy')
        self._pending_topics = [name for name in dict.fromkeys(
            self._resolve(topic) for topic in extra) if name != joy_topic]
        self._writer = BagWriter(output or default_output_name(), storage)
        self._subscriptions_by_topic = {}
        self._offered_qos = {}   # topic -> its publishers' QoS, seen at its first message
        self._types = {}         # topic -> its message type, subscribed to
        self._warned_topics = set()
        self.exit_code = 0
        self.done = Future()
        self._subscribe(joy_topic, JOY_TYPE)
        self.create_timer(_FLUSH_PERIOD, self._flush)
        if self._pending_topics:
            self._discovery_timer = self.create_timer(_DISCOVERY_PERIOD, self._discover_types)
        self.get_logger().info(
            f'recording {", ".join([*self._subscriptions_by_topic, *self._pending_topics])} '
            f'to {self._writer.path} ({storage})')

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        self._close_bag()
        return super().destroy_node()

    def _resolve(self, topic):
        try:
            return self.resolve_topic_name(topic)
        except (InvalidTopicNameException, _rclpy.RCLError):
            raise ParameterError(f'topics: {topic!r} is not a valid topic name') from None

    def _subscribe(self, topic, msgtype):
        # A type name comes from any participant on the network: only a type the type
        # store knows may name a module to import.
        if msgtype not in TYPESTORE.types:
            raise BagError(f'cannot record {topic}: type {msgtype} is not in the Jazzy '
                           'type store of rosbags')
        message_class = _message_class(msgtype)
        self._types[topic] = msgtype
        self._subscriptions_by_topic[topic] = self.create_subscription(
            message_class, topic, lambda data, name=topic: self._write(name, data),
            QoSProfile(depth=_QUEUE_DEPTH), raw=True)

    def _discover_types(self):
        """Subscribe to each extra topic once the graph shows its one type."""
        types = dict(self.get_topic_names_and_types())
        for topic in list(self._pending_topics):
            if topic not in types:
                continue
            if len(types[topic]) != 1:
                self._warn_once(topic, f'not recording {topic}: it has several types '
                                       f'{types[topic]}')
                continue
            try:
                self._subscribe(topic, types[topic][0])
            except BagError as error:
                self._warn_once(topic, str(error))
            else:
                self.get_logger().info(f'recording {topic} ({types[topic][0]})')
            self._pending_topics.remove(topic)
        if not self._pending_topics:
            self._discovery_timer.cancel()

    def _write(self, topic, data):
        if self.done.done():
            return
        try:
            if not self._writer.has_topic(topic):
                # added at its first message, when its publishers' QoS is known: the
                # storage file and metadata.yaml must carry the same profiles
                self._offered_qos[topic] = self._publisher_qos(topic)
                self._writer.add_topic(topic, self._types[topic], self._offered_qos[topic])
            self._writer.write(topic, self.get_clock().now().nanoseconds, data)
        except BagError as error:
            self._stop_writing(error)

    def _flush(self):
        if self.done.done():
            return
        try:
            self._writer.flush()
        except BagError as error:
            self._stop_writing(error)

    def _stop_writing(self, error):
        """The disk refused a write: say so once, keep what was flushed, end the run."""
        self.exit_code = EXIT_WRITE_FAILED
        self._writer.abandon()
        sys.stderr.write(f'joy_record: error: {error}; stopped recording, the messages '
                         f'flushed before stay readable in {self._writer.path}\n')
        self.done.set_result(EXIT_WRITE_FAILED)

    def _publisher_qos(self, topic):
        """The QoS each publisher of ``topic`` offers, as rosbag2 records it."""
        return [offered_qos_entry(info.qos_profile)
                for info in self.get_publishers_info_by_topic(topic)]

    def _warn_once(self, topic, text):
        if topic not in self._warned_topics:
            self._warned_topics.add(topic)
            self.get_logger().warning(text)

    def _close_bag(self):
        if self.done.done():
            return
        for topic, msgtype in self._types.items():
            if not self._writer.has_topic(topic):   # subscribed, no message: listed with 0
                self._offered_qos[topic] = self._publisher_qos(topic) \
                    if self.context.ok() else []
                self._writer.add_topic(topic, msgtype, self._offered_qos[topic])
        counts = dict(self._writer.message_counts)
        self._writer.close()
        write_jazzy_metadata(self._writer.path, self._offered_qos)
        listed = ', '.join(f'{topic}: {count}' for topic, count in counts.items())
        # stderr as well: the ROS logger may already be shut down after a signal.
        sys.stderr.write(f'joy_record: recorded {sum(counts.values())} messages '
                         f'({listed}) to {self._writer.path}\n')


def offered_qos_entry(profile) -> dict:
    """A publisher's QoS, as the graph reports it, as an ``offered_qos_profiles`` entry.

    Discovery does not carry history and depth, so the graph reports them as unknown and
    0, and rosbag2 records them so.
    """
    return qos_profile_entry(
        history=HistoryPolicy(profile.history).name.lower(), depth=profile.depth,
        reliability=ReliabilityPolicy(profile.reliability).name.lower(),
        durability=DurabilityPolicy(profile.durability).name.lower(),
        deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=LivelinessPolicy(profile.liveliness).name.lower(),
        liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def _message_class(msgtype):
    """The Python class of a ROS message type given as 'package/msg/Name'."""
    package, _, name = msgtype.partition('/msg/')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError, ValueError):
        raise BagError(f'cannot record type {msgtype}: its Python message package is not '
                       'installed') from None


def main(args=None) -> int:
    """The joy_record executable: run the node; return the exit code."""
    return run('joy_record', JoyRecord, args)


if __name__ == '__main__':
    sys.exit(main())
