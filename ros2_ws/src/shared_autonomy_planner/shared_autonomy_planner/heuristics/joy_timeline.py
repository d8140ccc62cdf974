"""The times of one /joy stream: the sender's header stamps while they are sane.

The heuristic model runs its updates on the times of the /joy messages, so a message
stamped a day ahead would make it run a day of updates at once (the node froze), and
stamps that run backwards would hold every update at the first message (the node threw a
demonstration away). ``JoyTimeline`` takes each message's header stamp and its arrival
time and gives the message's time relative to the first message: the stamp's, unless the
stamp went back before the previous message's or runs more than ``tolerance_s`` ahead of
the arrival clock. Such a stamp is rejected: that message takes its time from the arrival
clock and the timeline re-anchors on it, so one bad stamp costs one message's timing and
a sender whose clock jumped is followed again from the next message on.
"""

from dataclasses import dataclass

# s a stamp may run ahead of the arrival clock: how much later than the ones after it the
# first message of a stream can arrive (a retransmission right after discovery).
DEFAULT_TOLERANCE_S = 2.0


@dataclass
class _Anchor:
    stamp: float | None         # header stamp (s) at the anchor; None for unstamped input
    arrival: float              # arrival clock (s) at the anchor
    at: float                   # timeline time (s) of the anchor


class JoyTimeline:
    """Message times (s since the first message) of one /joy stream."""

    def __init__(self, tolerance_s: float = DEFAULT_TOLERANCE_S) -> None:
        """An empty timeline; ``tolerance_s`` is how far ahead of arrival a stamp may be."""
        if not tolerance_s >= 0.0:
            raise ValueError(f'tolerance_s must not be negative, got {tolerance_s}')
        self.tolerance_s = tolerance_s
        self.rejected = 0               # stamps rejected so far
        self.last_rejection = ''        # why the last one was rejected
        self._anchor = None
        self._previous = None           # (stamp, arrival, at) of the previous message

    def time_of(self, stamp_s: float, arrival_s: float) -> float:
        """Time (s, not decreasing) of a message stamped ``stamp_s`` (0: unstamped) that
        arrived at ``arrival_s`` on the arrival clock."""
        stamp = stamp_s if stamp_s > 0.0 else None
        if self._anchor is None:
            self._anchor = _Anchor(stamp, arrival_s, 0.0)
            self._previous = (stamp, arrival_s, 0.0)
            return 0.0
        previous_stamp, previous_arrival, previous_at = self._previous
        anchor = self._anchor
        by_arrival = anchor.at + (arrival_s - anchor.arrival)
        if stamp is None:
            at = by_arrival
        elif anchor.stamp is None:      # the first stamped message of the stream
            at = previous_at + max(0.0, arrival_s - previous_arrival)
            self._anchor = _Anchor(stamp, arrival_s, at)
        else:
            by_stamp = anchor.at + (stamp - anchor.stamp)
            reason = ''
            if previous_stamp is not None and stamp < previous_stamp:
                reason = f'went back {previous_stamp - stamp:.3f} s'
            elif by_stamp > by_arrival + self.tolerance_s:
                reason = (f'runs {by_stamp - by_arrival:.3f} s ahead of its arrival '
                          f'(tolerance {self.tolerance_s:g} s)')
            if reason:
                self.rejected += 1
                self.last_rejection = reason
                at = previous_at + max(0.0, arrival_s - previous_arrival)
                self._anchor = _Anchor(stamp, arrival_s, at)
            else:
                at = by_stamp
        at = max(at, previous_at)
        self._previous = (stamp if stamp is not None else previous_stamp, arrival_s, at)
        return at
