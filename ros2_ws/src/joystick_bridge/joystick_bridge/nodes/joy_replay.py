"""joy_replay: the Joy topic of a rosbag2 played on /joy with the recorded timing.

Like ``ros2 bag play`` for one topic. The bag is read and checked completely before
anything is published; a playback thread sleeps until each message is due (the
executor's timers are too coarse for 1 kHz recordings). After the last message it waits
for the subscribers to acknowledge, logs the count and ends the process with code 0.

With ``clock: true`` it also publishes /clock from the recorded time, like ``ros2 bag play
--clock``: the bag timestamp of the playback position, ``clock_rate`` times a second and
just before each message (which then carries that time when restamped), so that nodes with
``use_sim_time: true`` run on the recording's time at any ``rate``. Unlike ``ros2 bag
play``, the clock runs on for ``clock_tail`` s of recorded time after the last message:
a node that acts on its input on a sim-time timer needs time to pass after it.
"""

import sys
import threading
import time

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Joy

from joystick_bridge.bag_io import read_joy_session
from joystick_bridge.errors import ParameterError
from joystick_bridge.nodes.lifecycle import run
from joystick_bridge.nodes.parameters import declare_all
from joystick_bridge.replay_timing import playback_schedule, ReplaySettings

_QUEUE_DEPTH = 1000  # messages kept for late acknowledgement by reliable subscribers
_ACK_TIMEOUT = 5.0  # s to wait for subscribers to acknowledge the last messages
_SUBSCRIBER_POLL = 0.02  # s between looks at the subscriber count


PARAMETERS = {
    'bag': ('', 'rosbag2 directory (or .mcap/.db3 file) to play'),
    'topic': ('', 'Joy topic in the bag; empty: its only Joy topic'),
    'rate': (1.0, 'playback speed factor'),
    'start_offset': (0.0, 's of the recording skipped'),
    'loop': (False, 'play again from the start when done'),
    'restamp': (True, 'header.stamp = when due: play start + recorded offset (true), or '
                'as recorded (false)'),
    'wait_for_subscribers': (1, 'subscribers on /joy to wait for before playing'),
    'subscriber_timeout': (10.0, 's to wait for them, then play anyway'),
    'clock': (False, 'publish /clock from the recorded time (ros2 bag play --clock)'),
    'clock_rate': (40.0, 'Hz of /clock between messages when clock is true'),
    'clock_tail': (1.0, 's of recorded time /clock runs on after the last message, so '
                        'that timers on simulated time see the end of the input'),
}


class JoyReplay(Node):
    def __init__(self, **kwargs):
        super().__init__('joy_replay', **kwargs)
        values = declare_all(self, PARAMETERS)
        bag, topic = values['bag'], values['topic']
        settings = ReplaySettings(rate=values['rate'], start_offset=values['start_offset'])
        self._loop = values['loop']
        self._restamp = values['restamp']
        self._wanted_subscribers = values['wait_for_subscribers']
        self._subscriber_timeout = values['subscriber_timeout']
        self._clock_rate = values['clock_rate'] if values['clock'] else 0.0
        self._clock_tail = values['clock_tail']
        if not 0.0 <= self._clock_tail <= 3600.0:
            raise ParameterError(f'clock_tail must be in [0, 3600] s, got {self._clock_tail}')
        if values['clock'] and not 0.0 < self._clock_rate <= 1000.0:
            raise ParameterError(f'clock_rate must be in (0, 1000] Hz, got {self._clock_rate}')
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
        self._clock_publisher = (self.create_publisher(Clock, 'clock', QoSProfile(depth=10))
                                 if self._clock_rate else None)
        self._rate = settings.rate
        self._sim_ns = None   # recorded time last published on /clock
        self.sent = 0
        self.done = Future()
        self._stop = threading.Event()
        self.get_logger().info(
            f'playing {len(self._schedule)} messages of {self._session.topic} from {bag} '
            f'({self._session.duration_s:.3f} s recorded) on {self._publisher.topic_name} '
            f'at rate {settings.rate:g}')
        self._thread = threading.Thread(target=self._play, name='joy_replay', daemon=True)
        self._thread.start()

    def destroy_node(self) -> None:
        """Stop the playback thread (saying how far it got), then destroy the node."""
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
        if self._clock_publisher is not None and self._clock_tail > 0.0:
            # Timers on simulated time still have to fire after the last message.
            start, first_ns = time.monotonic(), self._sim_ns
            if self._wait_until(start + self._clock_tail / self._rate, start, first_ns):
                return
            self._publish_clock(first_ns + round(self._clock_tail * 1e9))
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
        self._sim_ns = None
        first_ns = self._session.samples[self._schedule[0][0]].timestamp_ns
        start_ns = self.get_clock().now().nanoseconds
        for index, offset in self._schedule:
            if self._wait_until(start + offset, start, first_ns):
                return
            sample = self._session.samples[index]
            if self._clock_publisher is not None:
                self._publish_clock(sample.timestamp_ns)
            self._publisher.publish(self._message(sample, start_ns + round(offset * 1e9)))
            self.sent += 1

    def _wait_until(self, due, start, first_ns):
        """Sleep until ``due`` (monotonic s), ticking /clock meanwhile; True when stopped."""
        while True:
            remaining = due - time.monotonic()
            if remaining <= 0.0:
                return self._stop.is_set()
            if self._clock_publisher is not None:
                remaining = min(remaining, 1.0 / self._clock_rate)
            if self._stop.wait(remaining):
                return True
            if self._clock_publisher is not None and time.monotonic() < due:
                elapsed_ns = round((time.monotonic() - start) * self._rate * 1e9)
                self._publish_clock(first_ns + elapsed_ns)

    def _publish_clock(self, nanoseconds):
        nanoseconds = max(nanoseconds, self._sim_ns or 0)   # never backwards within a pass
        self._sim_ns = nanoseconds
        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(nanoseconds, 1_000_000_000)
        self._clock_publisher.publish(message)

    def _message(self, sample, due_ns):
        """The Joy of ``sample``; restamped with ``due_ns`` (the play start plus the
        sample's offset, not the instant this thread got to publish it, so the stamps keep
        the recording's timing however loaded the machine), or with the /clock time."""
        message = Joy()
        if self._restamp and self._clock_publisher is not None:
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(
                self._sim_ns, 1_000_000_000)   # the /clock time just published
        elif self._restamp:
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(
                due_ns, 1_000_000_000)
        else:
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(
                sample.stamp_ns, 1_000_000_000)
        message.header.frame_id = sample.frame_id
        message.axes = list(sample.axes)
        message.buttons = list(sample.buttons)
        return message


def main(args=None) -> int:
    """The joy_replay executable: run the node; return the exit code."""
    return run('joy_replay', JoyReplay, args)


if __name__ == '__main__':
    sys.exit(main())
