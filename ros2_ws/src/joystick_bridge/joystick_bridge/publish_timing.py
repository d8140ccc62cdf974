"""When to publish /joy: coalescing of bursts and autorepeat of an unchanged state.

Semantics (all times in seconds on a monotonic clock):
- a change starts a coalesce window; the state is published when the window that began
  at the first unpublished change has lasted ``coalesce_interval`` (0: at once), so a
  stream of events is published at most once per window and never delayed longer;
- with ``autorepeat_rate`` > 0 the current state is published again whenever that long
  has passed since the last publication, so a held stick keeps being reported.
"""

from dataclasses import dataclass

from joystick_bridge.errors import ParameterError


@dataclass(frozen=True)
class PublishTimingSettings:
    coalesce_interval: float = 0.001  # s, window that batches events into one message
    autorepeat_rate: float = 20.0  # Hz, republish an unchanged state; 0 disables

    def __post_init__(self):
        if not 0.0 <= self.coalesce_interval <= 1.0:
            raise ParameterError(
                f'coalesce_interval_ms must be in [0, 1000], got {self.coalesce_interval * 1e3}')
        if not 0.0 <= self.autorepeat_rate <= 1000.0:
            raise ParameterError(
                f'autorepeat_rate must be in [0, 1000] Hz, got {self.autorepeat_rate}')


class PublishSchedule:
    """Tracks pending changes and the last publication; answers when to publish next."""

    def __init__(self, settings):
        self.settings = settings
        self._pending_since = None
        self._last_publish = None

    def note_change(self, now) -> None:
        """The state changed at now: publish within the coalesce interval."""
        if self._pending_since is None:
            self._pending_since = now

    def next_deadline(self) -> float | None:
        """Time of the next publication, or None when nothing is due ever."""
        deadlines = []
        if self._pending_since is not None:
            deadlines.append(self._pending_since + self.settings.coalesce_interval)
        if self.settings.autorepeat_rate > 0.0 and self._last_publish is not None:
            deadlines.append(self._last_publish + 1.0 / self.settings.autorepeat_rate)
        return min(deadlines) if deadlines else None

    def is_due(self, now) -> bool:
        """Whether a publication is due at now."""
        deadline = self.next_deadline()
        return deadline is not None and now >= deadline

    def mark_published(self, now) -> None:
        """A publication went out at now: nothing pending, autorepeat from now."""
        self._pending_since = None
        self._last_publish = now

    def reset(self) -> None:
        """Nothing pending and no autorepeat until the next publication (device lost)."""
        self._pending_since = None
        self._last_publish = None
