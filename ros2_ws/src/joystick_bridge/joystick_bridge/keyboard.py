"""The keyboard stand-in for a joystick, without ROS: key decoding, layout, terminal mode.

Layout (the pushing interface's /joy layout): axes[0] pusher +y (left), axes[1] pusher
+x (forward), axes[2] rotation (counter-clockwise positive), buttons[0] trigger (on =
in contact), buttons[1] end of demonstration.

A terminal reports key presses, never releases, and repeats only the last key held: after
a press it waits its repeat delay (typically 0.25 to 0.66 s), then repeats the key at its
repeat rate (typically 25 to 33 Hz) until the key is let go. So a movement key counts as
held for ``key_timeout`` after its first press (long enough to bridge the repeat delay)
and, once it repeats, for only ``repeat_timeout`` after each repeat: letting go of a held
key stops the pusher within ``repeat_timeout``, not ``key_timeout``. x stops at once. The
trigger is a toggle (space): holding it together with a movement key cannot be seen
through a terminal.
"""

from dataclasses import dataclass
import os
import select
import termios
import tty

from joystick_bridge.errors import ParameterError, TerminalError

# key -> (axis index, direction)
AXIS_KEYS = {
    'w': (1, 1.0), 'up': (1, 1.0), 's': (1, -1.0), 'down': (1, -1.0),
    'a': (0, 1.0), 'left': (0, 1.0), 'd': (0, -1.0), 'right': (0, -1.0),
    'q': (2, 1.0), 'e': (2, -1.0),
}
TRIGGER_KEY = ' '
END_KEYS = ('\r', '\n')
STOP_KEY = 'x'
RESET_KEY = 'r'
AXIS_COUNT = 3
BUTTON_COUNT = 2
TRIGGER_BUTTON = 0
END_BUTTON = 1
_ARROWS = {'A': 'up', 'B': 'down', 'C': 'right', 'D': 'left'}
HELP_TEXT = '\r\n'.join((
    'key_joy: the keyboard as the pushing joystick (/joy)',
    '  w / up arrow     pusher forward, +x (axes[1])   s / down arrow   back, -x',
    '  a / left arrow   pusher left, +y (axes[0])      d / right arrow  right, -y',
    '  q / e            rotate (axes[2])               x                stop now',
    '  space            trigger on/off: hold contact with the box face (buttons[0])',
    '  Enter            end of the demonstration: the planner takes it (buttons[1])',
    '  r                reset: a new demonstration from where the box is now',
    '  Ctrl-C           quit',
    '  hold a movement key to keep moving; let go and the pusher stops'))


@dataclass(frozen=True)
class KeyJoySettings:
    axis_value: float = 1.0  # magnitude of an axis while its key is held, (0, 1]
    key_timeout: float = 0.7  # s a key counts as held after its first press (repeat delay)
    repeat_timeout: float = 0.15  # s a repeating key counts as held after each repeat
    end_hold: float = 0.5  # s the end button stays pressed after Enter

    def __post_init__(self):
        if not 0.0 < self.axis_value <= 1.0:
            raise ParameterError(f'axis_value must be in (0, 1], got {self.axis_value}')
        if not 0.0 < self.key_timeout <= 5.0:
            raise ParameterError(f'key_timeout must be in (0, 5] s, got {self.key_timeout}')
        if not 0.0 < self.repeat_timeout <= self.key_timeout:
            raise ParameterError(f'repeat_timeout must be in (0, key_timeout] s, got '
                                 f'{self.repeat_timeout}')
        if not 0.0 < self.end_hold <= 5.0:
            raise ParameterError(f'end_hold must be in (0, 5] s, got {self.end_hold}')


def decode_keys(data) -> list[str]:
    """Key names in a chunk read from a terminal: characters, arrow keys as 'up' etc."""
    text = data.decode(errors='replace')
    keys = []
    index = 0
    while index < len(text):
        if text.startswith('\x1b[', index) and index + 2 < len(text):
            keys.append(_ARROWS.get(text[index + 2], 'unknown'))
            index += 3
            continue
        keys.append(text[index].lower() if text[index].isalpha() else text[index])
        index += 1
    return keys


class KeyJoyState:
    """Axes and buttons as the keys pressed so far make them at a given time."""

    def __init__(self, settings):
        self.settings = settings
        self._held = {}  # axis -> (direction, time of last press, s it is held after it)
        self.trigger = False
        self._end_until = None

    def press(self, key, now) -> bool:
        """Apply one key; return whether it is bound."""
        if key in AXIS_KEYS:
            axis, direction = AXIS_KEYS[key]
            previous = self._held.get(axis)
            repeating = (previous is not None and previous[0] == direction
                         and now - previous[1] <= previous[2])
            self._held[axis] = (direction, now, self.settings.repeat_timeout if repeating
                                else self.settings.key_timeout)
        elif key == TRIGGER_KEY:
            self.trigger = not self.trigger
        elif key in END_KEYS:
            self._held.clear()
            self.trigger = False
            self._end_until = now + self.settings.end_hold
        elif key in (STOP_KEY, RESET_KEY):
            self._held.clear()
            if key == RESET_KEY:
                self.trigger = False
        else:
            return False
        return True

    def snapshot(self, now) -> tuple[tuple[float, ...], tuple[int, ...]]:
        """(axes, buttons) at ``now``; a key not repeated in time counts as released."""
        axes = [0.0] * AXIS_COUNT
        for axis, (direction, pressed, hold) in self._held.items():
            if now - pressed <= hold:
                axes[axis] = direction * self.settings.axis_value
        buttons = [0] * BUTTON_COUNT
        buttons[TRIGGER_BUTTON] = int(self.trigger)
        buttons[END_BUTTON] = int(self._end_until is not None and now < self._end_until)
        return tuple(axes), tuple(buttons)


def require_terminal(fd) -> None:
    """Raise TerminalError (one line) when fd is not a terminal."""
    if not os.isatty(fd):
        raise TerminalError('key_joy reads keys from a terminal, but its standard input is '
                            'not one (run it in its own terminal)')


def enter_cbreak(fd, signal_keys=True) -> list:
    """Keys arrive one by one without echo; return the settings to restore.

    With ``signal_keys`` false, Ctrl-C and Ctrl-Z arrive as keys instead of signals.
    """
    saved = termios.tcgetattr(fd)
    tty.setcbreak(fd)
    attributes = termios.tcgetattr(fd)
    attributes[3] &= ~termios.ECHO
    if not signal_keys:
        attributes[3] &= ~termios.ISIG
    termios.tcsetattr(fd, termios.TCSANOW, attributes)
    return saved


def restore_terminal(fd, saved) -> None:
    """Put the terminal settings saved by enter_cbreak back."""
    termios.tcsetattr(fd, termios.TCSADRAIN, saved)


def read_available(fd) -> bytes:
    """Bytes the terminal has ready now, without waiting (b'' when none)."""
    ready, _, _ = select.select([fd], [], [], 0.0)
    if not ready:
        return b''
    return os.read(fd, 1024)
