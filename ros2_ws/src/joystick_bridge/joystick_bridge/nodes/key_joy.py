"""key_joy: a terminal keyboard as a joystick, publishing the pushing interface's /joy.

Keys are read on a timer from the terminal on standard input (cbreak, no echo, no
signal keys, so that Ctrl-C arrives as a key); the node publishes the state at a fixed
rate. The reset key (r) releases everything and calls each service of
``reset_services`` (std_srvs/srv/Trigger; by default /heuristic_model/reset and
/nextage_sim/reset); one that is not there is reported in one line and skipped. Every
way out (Ctrl-C or Ctrl-D as keys, SIGINT, SIGTERM) publishes released sticks and
buttons first and restores the terminal's settings.
"""

import sys

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import Joy
from std_srvs.srv import Trigger

from joystick_bridge.errors import ParameterError
from joystick_bridge.keyboard import (
    AXIS_COUNT,
    BUTTON_COUNT,
    decode_keys,
    enter_cbreak,
    HELP_TEXT,
    KeyJoySettings,
    KeyJoyState,
    read_available,
    require_terminal,
    RESET_KEY,
    restore_terminal,
)
from joystick_bridge.nodes.joy_messages import stamped_joy
from joystick_bridge.nodes.lifecycle import run
from joystick_bridge.nodes.parameters import declare_all, STRING_ARRAY

_QUIT_KEYS = ('\x03', '\x04')  # Ctrl-C, Ctrl-D
_ACK_TIMEOUT = 2.0  # s to wait for subscribers to acknowledge the last message
DEFAULT_RESET_SERVICES = ('/heuristic_model/reset', '/nextage_sim/reset')


PARAMETERS = {
    'publish_rate': (50.0, 'Hz at which /joy is published'),
    'axis_value': (1.0, 'axis magnitude while a key is held'),
    'key_timeout': (KeyJoySettings.key_timeout, 's a key counts as held after its first press'),
    'repeat_timeout': (KeyJoySettings.repeat_timeout,
                       's a repeating key counts as held after each repeat'),
    'end_hold': (0.5, 's the end button stays pressed'),
    'frame_id': ('joy', 'header.frame_id of /joy'),
    'reset_services': ((), 'Trigger services the reset key calls; empty: the defaults',
                       STRING_ARRAY),
}


class KeyJoy(Node):
    def __init__(self, terminal_fd=0, **kwargs):
        super().__init__('key_joy', **kwargs)
        values = declare_all(self, PARAMETERS)
        rate = values['publish_rate']
        if not 1.0 <= rate <= 1000.0:
            raise ParameterError(f'publish_rate must be in [1, 1000] Hz, got {rate}')
        self._settings = KeyJoySettings(axis_value=values['axis_value'],
                                        key_timeout=values['key_timeout'],
                                        repeat_timeout=values['repeat_timeout'],
                                        end_hold=values['end_hold'])
        self._frame_id = values['frame_id']
        self._reset_clients = [self.create_client(Trigger, name)
                               for name in (values['reset_services'] or DEFAULT_RESET_SERVICES)]
        self.resets_requested = 0
        require_terminal(terminal_fd)
        self._state = KeyJoyState(self._settings)
        self._fd = terminal_fd
        self._last_status = None
        self.done = Future()
        self._publisher = self.create_publisher(Joy, 'joy', 10)
        self._timer = self.create_timer(1.0 / rate, self._tick)
        self._saved_terminal = enter_cbreak(terminal_fd, signal_keys=False)
        sys.stdout.write(HELP_TEXT + '\r\n')
        sys.stdout.flush()

    def destroy_node(self) -> None:
        """Release sticks and buttons and restore the terminal, then destroy the node."""
        self._finish()  # on a signal: released sticks and buttons, terminal restored
        return super().destroy_node()

    def _tick(self):
        now = self._clock_seconds()
        for key in decode_keys(read_available(self._fd)):
            if key in _QUIT_KEYS:
                self._finish()
                return
            self._state.press(key, now)
            if key == RESET_KEY:
                self._request_reset()
        axes, buttons = self._state.snapshot(now)
        self._publish(axes, buttons)
        self._show_status(axes, buttons)

    def _request_reset(self):
        """Call every reset service that is there; say in one line which is not."""
        self.resets_requested += 1
        for client in self._reset_clients:
            if not client.service_is_ready():
                self._say(f'reset: no {client.srv_name} service, skipped')
                continue
            future = client.call_async(Trigger.Request())
            future.add_done_callback(
                lambda done, name=client.srv_name: self._say(_reset_answer(name, done)))

    def _say(self, text):
        """A line of its own under the status line."""
        self._last_status = None
        sys.stdout.write('\r\x1b[K' + text + '\n')
        sys.stdout.flush()
        self.get_logger().info(text)

    def _finish(self):
        if self.done.done():
            return
        self._publish((0.0,) * AXIS_COUNT, (0,) * BUTTON_COUNT)
        # The process ends next: make sure the released state has reached subscribers.
        self._publisher.wait_for_all_acked(Duration(seconds=_ACK_TIMEOUT))
        self._restore_terminal()
        self.done.set_result(True)

    def _restore_terminal(self):
        if self._saved_terminal is not None:
            saved, self._saved_terminal = self._saved_terminal, None
            restore_terminal(self._fd, saved)
            sys.stdout.write('\n')
            sys.stdout.flush()

    def _publish(self, axes, buttons):
        self._publisher.publish(stamped_joy(self, axes, buttons, self._frame_id))

    def _show_status(self, axes, buttons):
        status = (axes, buttons)
        if status == self._last_status:
            return
        self._last_status = status
        sys.stdout.write('\r\x1b[K' + ' '.join(f'{value:+.2f}' for value in axes)
                         + f'  trigger {"ON " if buttons[0] else "off"}'
                         + ('  END' if buttons[1] else ''))
        sys.stdout.flush()

    def _clock_seconds(self):
        return self.get_clock().now().nanoseconds * 1e-9


def _reset_answer(name, future):
    """One line for the answer of the Trigger service ``name``."""
    error = future.exception()
    if error is not None:
        return f'reset: {name} failed: {error}'
    response = future.result()
    return f'reset: {name}: {"ok" if response.success else "refused"}: {response.message}'


def main(args=None) -> int:
    """The key_joy executable: run the node; return the exit code."""
    return run('key_joy', KeyJoy, args)


if __name__ == '__main__':
    sys.exit(main())
