"""The installed key_joy on a pseudo-terminal, typed into as a terminal does, its /joy heard.

bench/key_joy.py (how long the pusher moves after a key is let go) and
scripts/record_human_sessions.py (keyboard sessions) drive key_joy this way: the executable
``ros2 run joystick_bridge key_joy`` starts, with its installed parameter file, reads the
pty's slave side as its terminal; what is written to ``master`` is what it reads as typed
keys. A node in a context of its own hears /joy on a spinner thread and hands each message
to ``on_joy``.
"""

import os
import pty
import signal
import subprocess
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import Joy

from shared_autonomy_planner.harness.graph_run import NodeCommand, spin_until_shutdown

STOP_TIMEOUT_S = 30.0   # s key_joy gets to exit after SIGINT


def _drain(master: int) -> None:
    """Read and drop what key_joy writes to its terminal until the pty closes."""
    while True:
        try:
            if not os.read(master, 1024):
                return
        except OSError:
            return


class KeyJoyTerminal:
    """key_joy on a pty plus a /joy listener; a context manager that stops both.

    ``overrides`` are ``-p name:=value`` on top of the installed config/key_joy.yaml;
    ``on_joy(message)`` runs on the spinner thread for every /joy; ``seen`` counts them.
    """

    def __init__(self, on_joy, overrides: dict | None = None, node_name: str = 'key_joy_terminal',
                 depth: int = 100):
        self._on_joy_callback = on_joy
        self._command = NodeCommand('joystick_bridge', 'key_joy',
                                    overrides=tuple((overrides or {}).items()))
        self._node_name = node_name
        self._depth = depth
        self.seen = 0
        self.master = None

    def __enter__(self) -> 'KeyJoyTerminal':
        """Start key_joy on a new pty and the listener in a new context."""
        self.master, self._slave = pty.openpty()
        threading.Thread(target=_drain, args=(self.master,), daemon=True).start()
        self.process = subprocess.Popen(self._command.argv(), stdin=self._slave,
                                        stdout=self._slave, stderr=subprocess.PIPE)
        self._context = Context()
        rclpy.init(context=self._context)
        self._executor = SingleThreadedExecutor(context=self._context)
        self.node = rclpy.create_node(self._node_name, context=self._context)
        self.node.create_subscription(Joy, '/joy', self._on_joy, self._depth)
        self._executor.add_node(self.node)
        self._spinner = threading.Thread(target=spin_until_shutdown,
                                         args=(self._executor, self._context), daemon=True)
        self._spinner.start()
        return self

    def _on_joy(self, message):
        self.seen += 1
        self._on_joy_callback(message)

    def wait_for_joy(self, timeout_s: float = 60.0) -> bool:
        """Wait until key_joy's first /joy has arrived; whether it did within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while self.seen == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        return self.seen > 0

    def type(self, data: bytes) -> float:
        """Write ``data`` as typed keys; the monotonic instant it was written."""
        os.write(self.master, data)
        return time.monotonic()

    def type_at_times(self, events) -> None:
        """Write each ``(t, data)`` of ``events`` (bytes, ``t`` s from now) at its time."""
        start = time.monotonic()
        for t, data in events:
            delay = start + t - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            self.type(data)

    def __exit__(self, *exc_info) -> None:
        """Stop key_joy with SIGINT (as Ctrl-C does), then the listener, then close the pty."""
        self.process.send_signal(signal.SIGINT)
        self.process.communicate(timeout=STOP_TIMEOUT_S)
        self.node.destroy_node()
        self._context.try_shutdown()
        self._spinner.join(timeout=2.0)
        os.close(self._slave)
        os.close(self.master)
