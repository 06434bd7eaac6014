"""The link as the supervisor judges it: telemetry timeouts and the loop latency.

The latency is measured with TIMESYNC probes (docs/method.md#latency,
:class:`~stwind_companion.mavlink.telemetry.LoopLatency`); the laws tolerate up to
``link.latency_max_s``. No accepted sample for ``link.timeout_s`` is a link loss.
"""

from __future__ import annotations

import math

LATENCY_SAMPLES_NEEDED = 3
"""TIMESYNC answers before the loop latency counts as measured (engaging waits for them)."""
OVERDUE_PROBE_PERIOD_S = 0.1
"""TIMESYNC probe period (vehicle s) while an answer is overdue."""


class LinkGuard:
    def __init__(self, link_cfg, vehicle):
        self.cfg = link_cfg
        self.vehicle = vehicle
        self.latency = vehicle.decoder.latency
        self.last_sample_at: float | None = None
        """Companion clock (s) of the last accepted sample."""
        self._next_probe_t = -math.inf

    @property
    def latency_measured(self) -> bool:
        return len(self.latency.samples) >= LATENCY_SAMPLES_NEEDED

    def silent(self, now_s: float) -> bool:
        """No accepted sample for ``link.timeout_s`` at companion clock ``now_s`` (after one)."""
        return self.last_sample_at is not None and now_s - self.last_sample_at > self.cfg.timeout_s

    def latency_too_high(self, now_s: float | None) -> bool:
        """The median of at least 3 answers above what the laws tolerate, or answers
        overdue at sample time ``now_s`` for as long as a link loss (an uplink that has
        died; a spike shorter than that is the median's to judge)."""
        lat = self.latency
        if not self.latency_measured:
            return False
        if lat.median_s > self.cfg.latency_max_s:
            return True
        silent_s = max(self.cfg.latency_max_s, self.cfg.timeout_s)
        return now_s is not None and lat.overdue_s(now_s) > silent_s

    def probe(self, t: float) -> None:
        """On a sample at vehicle time ``t``: a TIMESYNC probe when one is due."""
        if t < self._next_probe_t:
            return
        # quicker until the latency is known, and while an answer is overdue (a
        # stalled uplink then shows in LoopLatency.overdue_s within ~0.1 s)
        if not self.latency_measured:
            period = 0.0
        elif self.latency.oldest_unanswered_s(t) > 0.5 * self.cfg.latency_max_s:
            period = OVERDUE_PROBE_PERIOD_S
        else:
            period = self.cfg.latency_probe_period_s
        self._next_probe_t = t + period
        self.vehicle.probe_latency()
