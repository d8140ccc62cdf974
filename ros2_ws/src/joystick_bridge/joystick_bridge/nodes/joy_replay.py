"""joy_replay: the Joy topic of a rosbag2 played on /joy with the recorded timing.

Like ``ros2 bag play`` for one topic. The bag is read and checked completely before
anything is published; a playback thread sleeps until each message is due (the
executor's timers are too coarse for 1 kHz recordings). After the last message it waits
for the subscribers to acknowledge, logs the count and ends the process with code 0.
"""

import sys
import threading
import time

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.task import Future
from sensor_msgs.msg import Joy

from joystick_bridge.bag_io import read_joy_session
from joystick_bridge.errors import ParameterError
from joystick_bridge.nodes.lifecycle import run
from joystick_bridge.nodes.parameters import declare
from joystick_bridge.replay_timing import playback_schedule, ReplaySettings

_QUEUE_DEPTH = 1000  # messages kept for late acknowledgement by reliable subscribers
_ACK_TIMEOUT = 5.0  # s to wait for subscribers to acknowledge the last messages
_SUBSCRIBER_POLL = 0.02  # s between looks at the subscriber count


class JoyReplay(Node):
    def __init__(self, **kwargs):
        super().__init__('joy_replay', **kwargs)
        bag = declare(self, 'bag', '', 'rosbag2 directory (or .mcap/.db3 file) to play')
        topic = declare(self, 'topic', '', 'Joy topic in the bag; empty: its only Joy topic')
        settings = ReplaySettings(
            rate=declare(self, 'rate', 1.0, 'playback speed factor'),
            start_offset=declare(self, 'start_offset', 0.0, 's of the recording skipped'))
        self._loop = declare(self, 'loop', False, 'play again from the start when done')
        self._restamp = declare(self, 'restamp', True,
                                'header.stamp = when due: play start + recorded offset '
                                '(true), or as recorded (false)')
        self._wanted_subscribers = declare(self, 'wait_for_subscribers', 1,
                                           'subscribers on /joy to wait for before playing')
        self._subscriber_timeout = declare(self, 'subscriber_timeout', 10.0,
                                           's to wait for them, then play anyway')
        if self._wanted_subscribers < 0:
            raise ParameterError(
                f'wait_for_subscribers must be >= 0, got {self._wanted_subscribers}')
        if not 0.0 <= self._subscriber_timeout <= 3600.0:
            raise ParameterError(
                f'subscriber_timeout must be in [0, 3600] s, got {self._subscriber_timeout}')
        if not bag:
            raise ParameterError('parameter bag is required (-p bag:=<rosbag2 directory>)')
        self._session = read_joy_session(bag, topic)
        if self._session.recovered:
            self.get_logger().warning(self._session.recovered)
        self._schedule = playback_schedule(
            [sample.timestamp_ns for sample in self._session.samples], settings)
        self._publisher = self.create_publisher(Joy, 'joy', QoSProfile(depth=_QUEUE_DEPTH))
        self.sent = 0
        self.done = Future()
        self._stop = threading.Event()
        self.get_logger().info(
            f'playing {len(self._schedule)} messages of {self._session.topic} from {bag} '
            f'({self._session.duration_s:.3f} s recorded) on {self._publisher.topic_name} '
            f'at rate {settings.rate:g}')
        self._thread = threading.Thread(target=self._play, name='joy_replay', daemon=True)
        self._thread.start()

    def destroy_node(self):
        self._stop.set()
        self._thread.join(timeout=2.0)
        if not self.done.done():
            sys.stderr.write(f'joy_replay: stopped after sending {self.sent} messages\n')
        return super().destroy_node()

    def _play(self):
        self._wait_for_subscribers()
        while not self._stop.is_set():
            self._play_once()
            if not self._loop:
                break
        if self._stop.is_set():
            return
        self._publisher.wait_for_all_acked(Duration(seconds=_ACK_TIMEOUT))
        self.get_logger().info(f'replay finished: sent {self.sent} messages on '
                               f'{self._publisher.topic_name}')
        self.done.set_result(self.sent)

    def _wait_for_subscribers(self):
        if self._wanted_subscribers == 0:
            return
        deadline = time.monotonic() + self._subscriber_timeout
        while self._publisher.get_subscription_count() < self._wanted_subscribers:
            if time.monotonic() >= deadline:
                self.get_logger().warning(
                    f'{self._publisher.get_subscription_count()} of '
                    f'{self._wanted_subscribers} subscribers on {self._publisher.topic_name} '
                    f'after {self._subscriber_timeout:g} s; playing anyway')
                return
            if self._stop.wait(_SUBSCRIBER_POLL):
                return

    def _play_once(self):
        start = time.monotonic()
        # restamp: each message is stamped with the time it is due (the start of this play
        # plus its offset in the schedule), not the instant the thread got to publish it:
        # the stamps keep the recording's timing exactly, however loaded the machine.
        start_ns = self.get_clock().now().nanoseconds
        for index, offset in self._schedule:
            remaining = start + offset - time.monotonic()
            if remaining > 0.0 and self._stop.wait(remaining):
                return
            if self._stop.is_set():
                return
            due_ns = start_ns + round(offset * 1e9)
            self._publisher.publish(self._message(self._session.samples[index], due_ns))
            self.sent += 1

    def _message(self, sample, due_ns):
        message = Joy()
        if self._restamp:
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(
                due_ns, 1_000_000_000)
        else:
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(
                sample.stamp_ns, 1_000_000_000)
        message.header.frame_id = sample.frame_id
        message.axes = list(sample.axes)
        message.buttons = list(sample.buttons)
        return message


def main(args=None):
    return run('joy_replay', JoyReplay, args)


if __name__ == '__main__':
    sys.exit(main())
