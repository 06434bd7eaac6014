"""The control loop's latency in vehicle time, measured with MAVLink TIMESYNC.

ArduPilot answers a TIMESYNC with ``tc1 = 0`` at once with ``tc1`` = its own time since
boot in ns and our ``ts1`` echoed (``GCS_MAVLINK::handle_timesync`` in
``libraries/GCS_MAVLink/GCS_Common.cpp``). A probe sent right after a telemetry sample
stamped ``t`` (``time_boot_ms``) and answered at vehicle time ``tc1`` measures what the
laws suffer (docs/method.md#latency): the telemetry's age on arrival, the companion's
own turnaround and the uplink, all in the vehicle's clock, so the figure holds at any
simulator speed-up and needs no clock synchronisation.
"""

from __future__ import annotations

import collections
import itertools
import statistics

TOKEN_BASE = 0x5357_0000_0000_0000
"""ts1 values of our probes: far above a clock in ns, told apart from another sender's."""


class LoopLatency:
    """Pending TIMESYNC probes and the latencies their answers gave (s)."""

    def __init__(self, window: int = 9, max_pending: int = 32):
        self.samples: collections.deque[float] = collections.deque(maxlen=window)
        self._pending: collections.OrderedDict[int, float] = collections.OrderedDict()
        self._max_pending = max_pending
        self._tokens = itertools.count(TOKEN_BASE)
        self._last_answered = TOKEN_BASE - 1

    def new_probe(self, sample_time_s: float) -> int:
        """A token (the TIMESYNC ts1 to send) for a probe after the sample stamped
        ``sample_time_s``; old unanswered probes are forgotten."""
        token = next(self._tokens)
        self._pending[token] = sample_time_s
        while len(self._pending) > self._max_pending:
            self._pending.popitem(last=False)
        return token

    def on_timesync(self, tc1_ns: int, ts1: int) -> float | None:
        """A TIMESYNC received: our probe's answer gives one latency sample (s)."""
        if tc1_ns <= 0:
            return None  # a request (the autopilot's own), not an answer
        sent_at = self._pending.pop(int(ts1), None)
        if sent_at is None:
            return None
        self._last_answered = max(self._last_answered, int(ts1))
        latency = tc1_ns * 1e-9 - sent_at
        if latency < 0.0:
            return None  # answered before the sample's own stamp: not ours to trust
        self.samples.append(latency)
        return latency

    @property
    def median_s(self) -> float | None:
        """Median of the last answers; None before any."""
        return statistics.median(self.samples) if self.samples else None

    def overdue_s(self, now_s: float) -> float:
        """A lower bound on the latency (s) at sample time ``now_s`` from the answers still
        missing: with two or more probes unanswered since the newest answer, the older of
        them has waited ``now_s - sent`` already (an uplink that stalls while telemetry
        still flows). One missing answer alone is a lost packet, not a stall: 0."""
        waiting = [sent for token, sent in self._pending.items() if token > self._last_answered]
        return now_s - waiting[0] if len(waiting) >= 2 else 0.0

    def oldest_unanswered_s(self, now_s: float) -> float:
        """How long (s) the oldest probe sent since the newest answer has waited; 0 if none."""
        for token, sent in self._pending.items():
            if token > self._last_answered:
                return now_s - sent
        return 0.0

    def estimate_s(self, now_s: float) -> float | None:
        """The latency to act on: the median of the answers, or what the missing answers
        prove if that is more; None before any answer."""
        median = self.median_s
        return None if median is None else max(median, self.overdue_s(now_s))
