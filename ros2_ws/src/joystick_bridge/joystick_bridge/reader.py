"""The device side of joy_bridge without ROS: poll the device, decode, decide to publish.

``JoystickReader.poll`` waits at most a given time for events, keeps the joystick state
and tells the caller which snapshots to publish and what to report. Connection trouble
is reported once per episode (absent, disconnected, reconnected), never per retry.
"""

from dataclasses import dataclass
import select
import time

from joystick_bridge.device import DeviceDisconnectedError, JoystickDevice
from joystick_bridge.errors import DeviceError, DeviceUnavailableError, ParameterError
from joystick_bridge.joy_state import JoyState
from joystick_bridge.js_event import JsEventDecoder
from joystick_bridge.publish_timing import PublishSchedule


@dataclass(frozen=True)
class Notice:
    level: str  # 'info' or 'warning'
    text: str


@dataclass(frozen=True)
class PollResult:
    snapshots: tuple  # (axes tuple, buttons tuple) to publish, oldest first
    notices: tuple  # Notice, to log


class JoystickReader:
    """Owns the device connection, the event decoder, the joystick state and the schedule."""

    def __init__(self, path, mapping, timing, reconnect_interval=1.0, clock=time.monotonic):
        if not 0.0 < reconnect_interval <= 60.0:
            raise ParameterError(
                f'reconnect_interval_s must be in (0, 60], got {reconnect_interval}')
        self.path = path
        self.mapping = mapping
        self.reconnect_interval = reconnect_interval  # s between attempts to (re)open
        self._clock = clock
        self._schedule = PublishSchedule(timing)
        self._decoder = JsEventDecoder()
        self._state = JoyState(mapping)
        self._device = None
        self._next_attempt = 0.0
        self._reported_problem = None  # text of the last connection problem reported
        self._reported_rejected = False

    @property
    def connected(self) -> bool:
        """Whether the device is open."""
        return self._device is not None

    def poll(self, max_wait) -> PollResult:
        """Wait up to ``max_wait`` s for input; return what to publish and to report."""
        notices = []
        snapshots = []
        if self._device is None:
            self._try_connect(notices)
            if self._device is None:
                wait = min(max_wait, max(0.0, self._next_attempt - self._clock()))
                time.sleep(wait)
                return PollResult((), tuple(notices))
        if self._wait_readable(max_wait):
            self._read_available(notices, snapshots)
        now = self._clock()
        if self._device is not None and self._schedule.is_due(now):
            snapshots.append(self._state.snapshot())
            self._schedule.mark_published(now)
        return PollResult(tuple(snapshots), tuple(notices))

    def close(self) -> tuple[tuple[float, ...], tuple[int, ...]] | None:
        """Close the device; return the released state to publish last, or None."""
        if self._device is None:
            return None
        self._device.close()
        self._device = None
        if not (self._state.axes or self._state.buttons):
            return None
        self._state.neutral()
        return self._state.snapshot()

    def _try_connect(self, notices):
        now = self._clock()
        if now < self._next_attempt:
            return
        self._next_attempt = now + self.reconnect_interval
        try:
            device = JoystickDevice.open(self.path)
        except DeviceUnavailableError as error:
            self._report_problem(notices, 'unavailable', f'{error}; retrying every '
                                                         f'{self.reconnect_interval:g} s')
            return
        except DeviceError as error:
            self._report_problem(notices, 'not a joystick', f'{error}; retrying every '
                                                            f'{self.reconnect_interval:g} s')
            return
        self._device = device
        self._decoder.reset()
        self._state = JoyState(self.mapping, device.axis_count, device.button_count)
        self._schedule.reset()
        described = f' ({device.name}, {device.axis_count} axes, {device.button_count} buttons)' \
            if device.name else ''
        notices.append(Notice('info', f'joystick device {self.path} opened{described}'))
        self._reported_problem = None

    def _wait_readable(self, max_wait):
        """Whether the device has data or hung up within the wait.

        A FIFO that no writer has opened yet reads as end of file but is never reported
        ready by poll(), so reading only after poll() tells "no writer yet" from "closed".
        """
        deadline = self._schedule.next_deadline()
        timeout = max_wait if deadline is None else min(max_wait, deadline - self._clock())
        poller = select.poll()
        poller.register(self._device.fd, select.POLLIN | select.POLLPRI)
        return bool(poller.poll(max(0.0, timeout) * 1e3))

    def _read_available(self, notices, snapshots):
        try:
            data = self._device.read()
        except DeviceDisconnectedError as reason:
            self._disconnect(notices, snapshots, str(reason))
            return
        if not data:
            return
        changed = False
        for event in self._decoder.feed(data):
            # The state the driver reports on open is published even when it is all zeros
            # (as joy_linux does), so a subscriber sees the device before it is touched.
            changed = self._state.apply(event) or event.is_init or changed
        if changed:
            self._schedule.note_change(self._clock())
        if self._decoder.rejected and not self._reported_rejected:
            self._reported_rejected = True
            notices.append(Notice(
                'warning', f'dropped js_event records of unknown type from {self.path} '
                '(neither button nor axis); further ones are dropped silently'))

    def _disconnect(self, notices, snapshots, reason):
        self._device.close()
        self._device = None
        self._next_attempt = self._clock() + self.reconnect_interval
        self._schedule.reset()
        if self._state.axes or self._state.buttons:
            # Released sticks and buttons, so that nothing downstream keeps a held input.
            self._state.neutral()
            snapshots.append(self._state.snapshot())
        self._report_problem(notices, 'unavailable',
                             f'joystick device {self.path} disconnected ({reason}); '
                             f'retrying every {self.reconnect_interval:g} s')

    def _report_problem(self, notices, kind, text):
        # Once per kind of problem: an absent device is not reported at every retry, and
        # a device that disappeared is not reported again as absent.
        if self._reported_problem != kind:
            self._reported_problem = kind
            notices.append(Notice('warning', text))
