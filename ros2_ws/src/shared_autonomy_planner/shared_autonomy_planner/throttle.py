"""Warnings that repeat at most once per period for each kind, counting the rest."""

import time


class WarningThrottle:
    """Says whether a warning of a given kind is due, and how many were held back."""

    def __init__(self, period_s: float, clock=time.monotonic) -> None:
        """At most one warning per kind every ``period_s`` seconds of ``clock``."""
        self.period_s = period_s
        self._clock = clock
        self._last = {}           # kind -> clock time of its last warning
        self._held = {}           # kind -> warnings held back since then

    def due(self, kind) -> int | None:
        """None if a warning of ``kind`` is to be held back now; else how many were held
        back since the last one of that kind (0 for the first)."""
        now = self._clock()
        last = self._last.get(kind)
        if last is not None and now - last < self.period_s:
            self._held[kind] = self._held.get(kind, 0) + 1
            return None
        self._last[kind] = now
        return self._held.pop(kind, 0)
