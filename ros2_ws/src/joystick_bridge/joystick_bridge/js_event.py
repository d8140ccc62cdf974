"""The Linux joystick API's event records (linux/joystick.h, struct js_event).

Each record is 8 bytes in the host's byte order: ``__u32 time`` (ms), ``__s16 value``,
``__u8 type``, ``__u8 number``. ``type`` is JS_EVENT_BUTTON or JS_EVENT_AXIS, OR-ed with
JS_EVENT_INIT for the synthetic events the driver sends on open to report the state.
"""

from dataclasses import dataclass
import struct

JS_EVENT_BUTTON = 0x01
JS_EVENT_AXIS = 0x02
JS_EVENT_INIT = 0x80
JS_EVENT_FORMAT = struct.Struct('=IhBB')
JS_EVENT_SIZE = JS_EVENT_FORMAT.size  # 8 bytes
AXIS_MAX = 32767  # magnitude of a full-scale axis value


@dataclass(frozen=True)
class JsEvent:
    """One decoded js_event."""

    time_ms: int  # driver timestamp, ms, wraps at 2**32
    value: int  # axis position in [-32767, 32767] (+ right/down) or button 0/1
    kind: int  # JS_EVENT_BUTTON or JS_EVENT_AXIS (the INIT flag removed)
    number: int  # axis or button index
    is_init: bool  # part of the initial state the driver reports on open


def pack_js_event(time_ms, value, kind, number, is_init=False) -> bytes:
    """The 8 bytes the driver would write for this event (used by tests and benchmarks)."""
    kind_byte = kind | (JS_EVENT_INIT if is_init else 0)
    return JS_EVENT_FORMAT.pack(time_ms & 0xFFFFFFFF, value, kind_byte, number)


class JsEventDecoder:
    """Splits a byte stream into js_events; keeps a partial record for the next read.

    Records whose type is neither button nor axis are counted in ``rejected`` and
    dropped, so that the caller can warn about them.
    """

    def __init__(self):
        self._pending = b''
        self.rejected = 0

    def feed(self, data) -> list[JsEvent]:
        """Decode every complete record in ``self._pending + data``; return the events."""
        buffer = self._pending + data
        whole = len(buffer) - len(buffer) % JS_EVENT_SIZE
        self._pending = buffer[whole:]
        events = []
        for time_ms, value, type_byte, number in JS_EVENT_FORMAT.iter_unpack(buffer[:whole]):
            kind = type_byte & ~JS_EVENT_INIT
            if kind not in (JS_EVENT_BUTTON, JS_EVENT_AXIS):
                self.rejected += 1
                continue
            events.append(JsEvent(time_ms, value, kind, number, bool(type_byte & JS_EVENT_INIT)))
        return events

    def reset(self) -> None:
        """Forget a partial record (the device was reopened)."""
        self._pending = b''
