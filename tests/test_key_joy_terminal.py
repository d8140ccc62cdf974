"""The harness's KeyJoyTerminal (bench/key_joy.py, scripts/record_human_sessions.py): the
installed key_joy on a pseudo-terminal hears what is typed, and /joy comes back."""

import threading
import time

from shared_autonomy_planner.harness.key_joy_terminal import KeyJoyTerminal

TIMEOUT_S = 60.0


class Forward:
    """The forward axis of every /joy heard, in order."""

    def __init__(self):
        self.values = []
        self._lock = threading.Lock()

    def on_joy(self, message):
        with self._lock:
            self.values.append(float(message.axes[1]))

    def after(self, count):
        with self._lock:
            return self.values[count:]


def test_a_typed_key_moves_the_axis_and_its_release_brings_it_back():
    forward = Forward()
    with KeyJoyTerminal(forward.on_joy, {'publish_rate': 20.0}) as terminal:
        assert terminal.wait_for_joy(timeout_s=TIMEOUT_S)
        deadline = time.monotonic() + TIMEOUT_S
        while 1.0 not in forward.after(0) and time.monotonic() < deadline:
            terminal.type(b'w')             # a held key: the terminal repeats it
            time.sleep(0.05)
        assert 1.0 in forward.after(0), forward.after(0)
        held = len(forward.after(0))
        deadline = time.monotonic() + TIMEOUT_S
        while 0.0 not in forward.after(held) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert 0.0 in forward.after(held), 'the axis did not come back after the release'
        assert terminal.seen >= held
    assert terminal.process.returncode == 0
