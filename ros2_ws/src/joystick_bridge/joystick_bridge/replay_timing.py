"""When each recorded message is due during a replay, relative to the start of playback."""

from dataclasses import dataclass

from joystick_bridge.errors import ParameterError

MAX_RATE = 1000.0  # fastest playback speed factor accepted


@dataclass(frozen=True)
class ReplaySettings:
    rate: float = 1.0  # playback speed factor: 2 plays twice as fast
    start_offset: float = 0.0  # s of recording skipped at the start

    def __post_init__(self):
        if not 0.0 < self.rate <= MAX_RATE:
            raise ParameterError(f'rate must be in (0, {MAX_RATE:g}], got {self.rate}')
        if self.start_offset < 0.0:
            raise ParameterError(f'start_offset must be >= 0 s, got {self.start_offset}')


def playback_schedule(timestamps_ns, settings) -> tuple[tuple[int, float], ...]:
    """(index, seconds after playback start) for every message played, in order.

    Messages recorded before ``start_offset`` are skipped; the first one played is due at
    once and the rest keep the recorded gaps divided by ``rate``.
    """
    if not timestamps_ns:
        return ()
    begin = timestamps_ns[0] + round(settings.start_offset * 1e9)
    played = [(index, stamp) for index, stamp in enumerate(timestamps_ns) if stamp >= begin]
    if not played:
        duration = (timestamps_ns[-1] - timestamps_ns[0]) * 1e-9
        raise ParameterError(f'start_offset {settings.start_offset:g} s is beyond the end of '
                             f'the recording ({duration:.3f} s)')
    first = played[0][1]
    return tuple((index, (stamp - first) * 1e-9 / settings.rate) for index, stamp in played)
