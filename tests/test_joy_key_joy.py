"""key_joy driven through a pseudo-terminal: the pushing interface's /joy layout, and the
terminal's settings restored on every way out."""

import os
import pty
import signal
import subprocess
import termios
import threading
import time

from joy_test_helpers import JoyCollector, run_node, start_node
import pytest
from ros_helpers import REPO_ROOT, spin_until

TIMEOUT = 30.0


class Terminal:
    """A pseudo-terminal whose slave end is key_joy's stdin and stdout."""

    def __init__(self):
        self.master, self.slave = pty.openpty()
        self.original = termios.tcgetattr(self.slave)
        self.output = bytearray()
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()

    def _drain(self):
        while True:
            try:
                chunk = os.read(self.master, 1024)
            except OSError:
                return
            if not chunk:
                return
            self.output += chunk

    def type(self, keys):
        os.write(self.master, keys)

    def close(self):
        os.close(self.slave)
        os.close(self.master)


@pytest.fixture
def terminal():
    term = Terminal()
    try:
        yield term
    finally:
        term.close()


def start_key_joy(terminal, env, **params):
    return start_node('key_joy', params, env, params_file=REPO_ROOT / 'config' / 'key_joy.yaml',
                      stdin=terminal.slave, stdout=terminal.slave, stderr=subprocess.PIPE)


def make_listener(ros_context, ros_executor):
    import rclpy

    node = rclpy.create_node('key_joy_test_listener', context=ros_context)
    ros_executor.add_node(node)
    return node, JoyCollector(node)


def hold(ros_executor, terminal, joy, key, axes, buttons=(0, 0)):
    """Type ``key`` repeatedly (as a terminal repeats a held key) until /joy shows it."""
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline:
        terminal.type(key)
        if spin_until(ros_executor, lambda: joy.last_matches(axes, buttons), 0.1):
            return True
    return False


def press(ros_executor, terminal, joy, key, axes, buttons):
    terminal.type(key)
    return spin_until(ros_executor, lambda: joy.last_matches(axes, buttons), TIMEOUT)


def test_keys_drive_the_pushing_layout_and_ctrl_c_restores_the_terminal(
        terminal, ros_context, ros_executor, child_env):
    process = start_key_joy(terminal, child_env, key_timeout=0.3, end_hold=0.3)
    node, joy = make_listener(ros_context, ros_executor)
    try:
        assert spin_until(ros_executor, lambda: joy.last_matches([0, 0, 0], [0, 0]), TIMEOUT)
        assert joy.messages[-1].header.frame_id == 'joy'
        # While it runs the terminal is in cbreak mode without echo or signal keys.
        local_flags = termios.tcgetattr(terminal.slave)[3]
        assert not local_flags & (termios.ICANON | termios.ECHO | termios.ISIG)

        assert hold(ros_executor, terminal, joy, b'w', [0.0, 1.0, 0.0])  # +x forward
        assert hold(ros_executor, terminal, joy, b'a', [1.0, 0.0, 0.0])  # +y left, w released
        assert hold(ros_executor, terminal, joy, b'd', [-1.0, 0.0, 0.0])
        assert hold(ros_executor, terminal, joy, b's', [0.0, -1.0, 0.0])
        assert hold(ros_executor, terminal, joy, b'q', [0.0, 0.0, 1.0])  # rotation
        assert hold(ros_executor, terminal, joy, b'e', [0.0, 0.0, -1.0])
        assert hold(ros_executor, terminal, joy, b'\x1b[A', [0.0, 1.0, 0.0])  # arrow up
        # Not repeated any more: released after key_timeout.
        assert spin_until(ros_executor, lambda: joy.last_matches([0, 0, 0]), TIMEOUT)

        assert press(ros_executor, terminal, joy, b' ', [0, 0, 0], [1, 0])  # trigger on
        assert hold(ros_executor, terminal, joy, b'w', [0.0, 1.0, 0.0], [1, 0])  # pushing
        assert press(ros_executor, terminal, joy, b' ', None, [0, 0])  # trigger off
        assert press(ros_executor, terminal, joy, b'\r', [0, 0, 0], [0, 1])  # end
        assert spin_until(ros_executor, lambda: joy.last_matches([0, 0, 0], [0, 0]), TIMEOUT)

        hold(ros_executor, terminal, joy, b'w', [0.0, 1.0, 0.0])
        count = len(joy.messages)
        terminal.type(b'\x03')  # Ctrl-C arrives as a key
        _, stderr = process.communicate(timeout=TIMEOUT)
        assert process.returncode == 0, stderr
        # Its last word is released sticks and buttons.
        assert spin_until(ros_executor, lambda: len(joy.messages) > count
                          and joy.last_matches([0, 0, 0], [0, 0]), TIMEOUT)
    finally:
        node.destroy_node()
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert termios.tcgetattr(terminal.slave) == terminal.original
    assert b'trigger on/off' in bytes(terminal.output)   # the layout, printed on start
    assert b'reset: a new demonstration' in bytes(terminal.output)


@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGINT])
def test_signals_publish_a_safe_state_and_restore_the_terminal(
        terminal, ros_context, ros_executor, child_env, signum):
    process = start_key_joy(terminal, child_env)
    node, joy = make_listener(ros_context, ros_executor)
    try:
        # Keys typed before key_joy sets up the terminal are discarded, so wait for it.
        assert spin_until(ros_executor, lambda: joy.last_matches([0, 0, 0], [0, 0]), TIMEOUT)
        assert press(ros_executor, terminal, joy, b' ', [0, 0, 0], [1, 0])
        process.send_signal(signum)
        _, stderr = process.communicate(timeout=TIMEOUT)
        assert process.returncode == 0, stderr
        assert spin_until(ros_executor, lambda: joy.last_matches([0, 0, 0], [0, 0]), TIMEOUT)
    finally:
        node.destroy_node()
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert termios.tcgetattr(terminal.slave) == terminal.original


def test_exits_2_when_stdin_is_not_a_terminal(child_env):
    process = start_node('key_joy', {}, child_env, stdin=subprocess.DEVNULL,
                         stderr=subprocess.PIPE)
    _, stderr = process.communicate(timeout=TIMEOUT)
    assert process.returncode == 2
    assert stderr.strip() == ('key_joy: error: key_joy reads keys from a terminal, but its '
                              'standard input is not one (run it in its own terminal)')


def test_exits_2_for_a_bad_parameter(terminal, child_env):
    process = start_key_joy(terminal, child_env, axis_value=1.5)
    _, stderr = process.communicate(timeout=TIMEOUT)
    assert process.returncode == 2
    assert stderr.strip() == 'key_joy: error: axis_value must be in (0, 1], got 1.5'
    assert termios.tcgetattr(terminal.slave) == terminal.original


def test_exits_2_for_a_publish_rate_out_of_range(child_env):
    code, _, stderr = run_node('key_joy', {'publish_rate': 0.5}, child_env)
    assert code == 2 and 'publish_rate' in stderr
