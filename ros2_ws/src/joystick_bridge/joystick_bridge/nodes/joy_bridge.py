"""joy_bridge: a Linux joystick (/dev/input/js*) published as sensor_msgs/Joy on /joy.

The executor cannot wait on a file descriptor, so one reader thread blocks in poll() on
the device and publishes as soon as the core says so; it also retries a missing device.
The thread is stopped in destroy_node, before the context goes away.
"""

import sys
import threading

from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import Joy

from joystick_bridge.device import check_joystick_path, find_joystick_by_name
from joystick_bridge.errors import ParameterError
from joystick_bridge.joy_state import JoyMappingSettings
from joystick_bridge.nodes.joy_messages import stamped_joy
from joystick_bridge.nodes.lifecycle import run
from joystick_bridge.nodes.parameters import declare_all, INTEGER_ARRAY, overridden
from joystick_bridge.publish_timing import PublishTimingSettings
from joystick_bridge.reader import JoystickReader

_POLL_WAIT = 0.1  # s, longest the reader thread blocks before checking for shutdown
_ACK_TIMEOUT = 2.0  # s to wait for subscribers to acknowledge the last message
_DEVICE_DIRECTORY = '/dev/input'  # where dev_name is looked for


PARAMETERS = {
    'dev': ('/dev/input/js0', 'joystick device (js API) or a FIFO'),
    'dev_name': ('', "open the joystick of this driver name instead of dev, as joy_linux "
                     "does (dev when none has it); '' uses dev"),
    'deadzone': (0.05, 'fraction of full scale around centre mapped to 0, in [0, 1)'),
    'sticky_buttons': (False, 'a press toggles a button, releases are ignored'),
    'default_trig_val': (True, "joy_linux's name: publish the axis positions the driver "
                               'reports on open, so a released trigger reads its rest value '
                               '(1.0) before it is first moved; false: every axis reads 0.0 '
                               "until its first event (joy_linux's default)"),
    'invert_axes': ((), 'indices of axes to negate after the joy convention', INTEGER_ARRAY),
    'coalesce_interval_ms': (1, 'ms window that batches events into one message (the SDL '
                                "joy node's name)"),
    'coalesce_interval': (0.001, "s window that batches events into one message (joy_linux's "
                                 'name; set one of the two)'),
    'autorepeat_rate': (20.0, 'Hz, republish an unchanged state; 0 disables'),
    'frame_id': ('joy', 'header.frame_id of /joy'),
    'reconnect_interval_s': (1.0, 's between attempts to open an absent device'),
}


class JoyBridge(Node):
    def __init__(self, **kwargs):
        super().__init__('joy_bridge', **kwargs)
        values = declare_all(self, PARAMETERS)
        dev = values['dev']
        if values['dev_name']:
            found = find_joystick_by_name(values['dev_name'], _DEVICE_DIRECTORY)
            if found is None:
                self.get_logger().warning(f'no joystick named {values["dev_name"]!r} in '
                                          f'{_DEVICE_DIRECTORY}: using {dev}')
            else:
                dev = found
        mapping = JoyMappingSettings(deadzone=values['deadzone'],
                                     sticky_buttons=values['sticky_buttons'],
                                     invert_axes=values['invert_axes'],
                                     initial_axes=values['default_trig_val'])
        timing = PublishTimingSettings(coalesce_interval=_coalesce_interval(self, values),
                                       autorepeat_rate=values['autorepeat_rate'])
        self._frame_id = values['frame_id']
        if not self._frame_id:
            raise ParameterError('frame_id must not be empty')
        reconnect = values['reconnect_interval_s']
        check_joystick_path(dev)
        self._reader = JoystickReader(dev, mapping, timing, reconnect_interval=reconnect)
        self._publisher = self.create_publisher(Joy, 'joy', 10)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read_loop, name='joy_bridge_reader',
                                        daemon=True)
        self._thread.start()
        self.get_logger().info(f'reading {dev}, publishing {self._publisher.topic_name}')

    def destroy_node(self) -> None:
        """Stop the reader thread, publish the released state, then destroy the node."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        released = self._reader.close()
        if released is not None:
            # Nothing downstream should keep a held trigger after the bridge is gone.
            self._publish(*released)
            self._publisher.wait_for_all_acked(Duration(seconds=_ACK_TIMEOUT))
        return super().destroy_node()

    def _read_loop(self):
        logger = self.get_logger()
        while not self._stop.is_set():
            result = self._reader.poll(_POLL_WAIT)
            for notice in result.notices:
                # rclpy loggers refuse one call site with two severities: two call sites.
                if notice.level == 'warning':
                    logger.warning(notice.text)
                else:
                    logger.info(notice.text)
            for axes, buttons in result.snapshots:
                self._publish(axes, buttons)

    def _publish(self, axes, buttons):
        self._publisher.publish(stamped_joy(self, axes, buttons, self._frame_id))


def _coalesce_interval(node, values):
    """The batching window in s, from whichever of the two names was given (not both)."""
    given = overridden(node) & {'coalesce_interval', 'coalesce_interval_ms'}
    if len(given) == 2:
        raise ParameterError('give coalesce_interval (s, joy_linux) or coalesce_interval_ms '
                             '(ms, joy), not both')
    if 'coalesce_interval' in given:
        return values['coalesce_interval']
    return values['coalesce_interval_ms'] * 1e-3


def main(args=None) -> int:
    """The joy_bridge executable: run the node; return the exit code."""
    return run('joy_bridge', JoyBridge, args)


if __name__ == '__main__':
    sys.exit(main())
