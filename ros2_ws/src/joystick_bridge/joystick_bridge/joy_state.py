"""Axis and button state of a joystick with the joy package's conventions.

Axes are in [-1, 1] with left and forward positive (the driver reports right and down
positive, so every axis is negated), rescaled smoothly outside the deadzone so that the
output is continuous at its edge and reaches 1 at full deflection.
"""

from dataclasses import dataclass

from joystick_bridge.errors import ParameterError
from joystick_bridge.js_event import AXIS_MAX, JS_EVENT_AXIS, JS_EVENT_BUTTON

MAX_CHANNELS = 256  # js_event.number is one byte


@dataclass(frozen=True)
class JoyMappingSettings:
    """How raw events become /joy values."""

    deadzone: float = 0.05  # fraction of full scale in [0, 1) mapped to 0
    sticky_buttons: bool = False  # a press toggles the button; releases are ignored
    invert_axes: tuple[int, ...] = ()  # axis indices negated once more after the convention
    # Apply the axis positions the driver reports on open (JS_EVENT_INIT), so that a
    # released trigger reads its rest value (1.0 on most pads) from the start; False keeps
    # every axis at 0.0 until its first real event, as joy_linux's default_trig_val false.
    initial_axes: bool = True

    def __post_init__(self):
        if not 0.0 <= self.deadzone < 1.0:
            raise ParameterError(f'deadzone must be in [0, 1), got {self.deadzone}')
        bad = [axis for axis in self.invert_axes if not 0 <= axis < MAX_CHANNELS]
        if bad:
            raise ParameterError(f'invert_axes must be axis indices in 0..255, got {bad}')


def rescale_axis(raw_value, deadzone) -> float:
    """Driver value (+ right/down) -> joy value in [-1, 1] (+ left/forward), deadzone removed."""
    fraction = max(-1.0, min(1.0, raw_value / AXIS_MAX))
    magnitude = abs(fraction)
    if magnitude <= deadzone:
        return 0.0
    scaled = (magnitude - deadzone) / (1.0 - deadzone)
    return -scaled if fraction > 0 else scaled


class JoyState:
    """Current axes and buttons; arrays grow to the highest index seen (as joy_linux does)."""

    def __init__(self, settings, axis_count=0, button_count=0):
        self.settings = settings
        self.axes = [0.0] * axis_count
        self.buttons = [0] * button_count

    def apply(self, event) -> bool:
        """Update from one JsEvent; return whether the published state changed."""
        if event.kind == JS_EVENT_AXIS:
            return self._apply_axis(event)
        if event.kind == JS_EVENT_BUTTON:
            return self._apply_button(event)
        return False

    def neutral(self) -> None:
        """All axes centred and all buttons released (sizes kept)."""
        self.axes = [0.0] * len(self.axes)
        self.buttons = [0] * len(self.buttons)

    def snapshot(self) -> tuple[tuple[float, ...], tuple[int, ...]]:
        """(axes, buttons) as they are now, as tuples."""
        return tuple(self.axes), tuple(self.buttons)

    def _apply_axis(self, event):
        _grow(self.axes, event.number, 0.0)
        if event.is_init and not self.settings.initial_axes:
            return False
        value = rescale_axis(event.value, self.settings.deadzone)
        if event.number in self.settings.invert_axes:
            value = -value
        changed = self.axes[event.number] != value
        self.axes[event.number] = value
        return changed

    def _apply_button(self, event):
        grew = _grow(self.buttons, event.number, 0)
        if self.settings.sticky_buttons:
            # Sticky buttons start released; a press (not the initial report) toggles.
            if event.is_init or event.value == 0:
                return grew
            self.buttons[event.number] = 1 - self.buttons[event.number]
            return True
        value = 1 if event.value else 0
        changed = self.buttons[event.number] != value
        self.buttons[event.number] = value
        return changed or grew


def _grow(values, index, fill):
    """Extend ``values`` so that ``index`` exists; return whether it grew."""
    if index < len(values):
        return False
    values.extend([fill] * (index + 1 - len(values)))
    return True
