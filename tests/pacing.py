"""Speed-ups for autopilots that run against the wall clock, scaled to the CPU this host gives.

Lock-step flights do not need this: the fake autopilot waits for the companion. The real
ArduCopter SITL, and the fake when a test cuts a link or adds latency in wall time, run
free at a speed-up (vehicle seconds per wall second), and the companion has to keep up in
wall time: at 5x its 50 Hz loop is 250 cycles per wall second, with SITL and the test's
ground station on the same cores. Where other processes hold every core the companion
falls behind in vehicle time: a real effect, but of the test host, not of the flight
under test. So every free-running start asks :func:`paced` for its speed-up: the nominal
one on a host whose cores are free, proportionally less where they are not. Two busy
processes on a 2-core host leave it half: the real tier, nominally 5x, flies at 2.5x,
where every test was measured to pass under that load (at 5x some fell behind).
Every assertion is in vehicle time, so the figures do not depend on the pace.

The host is probed once per test session, before the first flight (``$STWIND_TEST_PACE``,
a factor in (0, 1], overrides the probe: 1 never slows down).
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import statistics
import time

PROBE_S = 0.2
"""The probe: one busy process per core for this long (wall s)."""
FULL_SHARE = 0.75
"""Where the probe's processes get at least this share of their cores, every test runs at
its nominal speed-up: an idle host gives 0.95-1, two hogs on two cores 0.5 (a host a
little busy is not slowed down, so the suite's time stays what CI budgets)."""
MIN_FACTOR = 0.2


def _busy(probe_s: float, results) -> None:
    wall0, cpu0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - wall0 < probe_s:
        pass
    results.put((time.process_time() - cpu0) / (time.perf_counter() - wall0))


def cpu_share() -> float:
    """The share of the host's cores this session can have now (0-1): one busy process
    per core, each measuring the CPU time it got. A single thread would not see two hogs
    on two cores (it gets a whole core while they share the other); a flight needs the
    companion, the autopilot and the test's ground station running at once."""
    ctx = multiprocessing.get_context("fork")
    results = ctx.Queue()
    probes = [ctx.Process(target=_busy, args=(PROBE_S, results)) for _ in range(os.cpu_count() or 1)]
    for p in probes:
        p.start()
    shares = [results.get(timeout=30.0) for _ in probes]
    for p in probes:
        p.join()
    return statistics.mean(shares)


@functools.cache
def pace_factor() -> float:
    override = os.environ.get("STWIND_TEST_PACE")
    if override:
        factor = float(override)
        if not 0.0 < factor <= 1.0:
            raise ValueError(f"$STWIND_TEST_PACE must be in (0, 1], not {override}")
        return factor
    share = cpu_share()
    _probed_share.append(share)
    return 1.0 if share >= FULL_SHARE else max(MIN_FACTOR, share)


_probed_share: list[float] = []


def describe() -> str:
    """One line for the session's summary: the pace and why."""
    factor = pace_factor()
    why = f"the probe got {_probed_share[0]:.0%} of the cores" if _probed_share else "$STWIND_TEST_PACE"
    return f"free-running autopilots at x{factor:.2f} of their nominal speed-up ({why})"


def paced(nominal: float) -> float:
    """The speed-up to run a nominally ``nominal``-x free-running flight at on this host (never below 1)."""
    return max(1.0, round(nominal * pace_factor(), 1))
