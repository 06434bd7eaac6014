"""Speed-ups for autopilots that run against the wall clock, scaled to the CPU this host gives.

Lock-step flights do not need this: the fake autopilot waits for the companion. The real
ArduCopter SITL, and the fake when a test cuts a link or adds latency in wall time, run
free at a speed-up (vehicle seconds per wall second), and the companion has to keep up in
wall time: at 5x its 50 Hz loop is 250 cycles per wall second, with SITL and the test's
ground station on the same cores. Where other processes hold every core the companion
falls behind in vehicle time: a real effect, but of the test host, not of the flight
under test. So every free-running start asks :func:`paced` for its speed-up: the nominal
one on a host that gives a busy thread a whole core, proportionally less where it gives
less. Every assertion is in vehicle time, so the figures do not depend on the pace.

The host is probed once per test session, before the first flight (``$STWIND_TEST_PACE``,
a factor in (0, 1], overrides the probe: 1 never slows down).
"""

from __future__ import annotations

import functools
import logging
import os
import statistics
import time

log = logging.getLogger(__name__)

PROBE_S = 0.05
"""One probe: a busy loop this long (wall s); the median of PROBES is taken."""
PROBES = 5
FULL_SHARE = 0.9
"""A thread given at least this share of a core runs every test at its nominal speed-up."""
SHARE_GAIN = 1.5
"""Factor per share below FULL_SHARE. Two busy processes on a 2-core host leave a probe
thread a third of a core; the real tier, nominally 5x, then flies at 2.5x, where every
test was measured to pass (at 5x some fell behind)."""
MIN_FACTOR = 0.2


def cpu_share() -> float:
    """The share of one core a busy thread of this process gets now (0-1)."""
    shares = []
    for _ in range(PROBES):
        wall0, cpu0 = time.perf_counter(), time.thread_time()
        while time.perf_counter() - wall0 < PROBE_S:
            pass
        shares.append((time.thread_time() - cpu0) / (time.perf_counter() - wall0))
    return statistics.median(shares)


@functools.cache
def pace_factor() -> float:
    override = os.environ.get("STWIND_TEST_PACE")
    if override:
        factor = float(override)
        if not 0.0 < factor <= 1.0:
            raise ValueError(f"$STWIND_TEST_PACE must be in (0, 1], not {override}")
        return factor
    share = cpu_share()
    factor = 1.0 if share >= FULL_SHARE else max(MIN_FACTOR, min(1.0, SHARE_GAIN * share))
    log.warning("host gives a busy thread %.2f of a core: free-running speed-ups x%.2f", share, factor)
    return factor


def paced(nominal: float) -> float:
    """The speed-up to run a nominally ``nominal``-x free-running flight at on this host (never below 1)."""
    return max(1.0, round(nominal * pace_factor(), 1))
