"""Latency robustness, flown the same way on the fake and on the real ArduCopter.

``stwind-companion run --engage auto --mission circle`` flies the 3 kg "+" frame in a
5 m/s wind through the test relay (``mavlink_relay``), which adds a round trip stepped
50 -> 100 -> 200 ms (half each way, in vehicle time) every ``STEP_S`` of the circle. The
companion measures the loop latency by TIMESYNC and the laws act on the state and the
reference predicted that far ahead (docs/method.md#latency). Then 400 ms, above
``link.latency_max_s``: the companion does not engage. Every figure is in vehicle time,
from the companion's flight log.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from both_autopilots import AUTOPILOTS, autopilot
from mavlink_relay import MavlinkRelay
from pacing import paced
from pymavlink import mavutil
from real_sitl_harness import COMPANION_3KG, ground_station, start_companion, write_config
from real_sitl_watch import ALARM_3KG, WIND_M_S, Watch, window, xy_error

from stwind_companion.config import load_config

LATENCY_STEPS_S = (0.05, 0.10, 0.20)
"""Round-trip latency the relay adds (half each way), one step per STEP_S of the circle."""
STEP_S = 30.0
STEADY_FROM_S = 10.0
"""Into each step: the median of the probes and the transient have settled by then."""
SPEEDUP = {"fake": paced(4.0), "real": paced(5.0)}
"""A stall of a busy host counts ``speed-up`` times in vehicle time, in the relay as in
the companion: these tests measure the laws' latency, not the host's. The real firmware
at the tier's 5x: its steady RMSE came out as at 4x (idle, 50 / 100 / 200 ms: 1.7 /
1.7-1.8 / 2.1-2.7 cm in seven flights at 5x, 1.7 / 1.8 / 2.3 at 4x). The fake, a Python
process beside the companion, the relay and the ground station, stays at 4x: at 5x one
of three flights flew the 200 ms step at 7.46 cm against its 7.5 cm bound (2.2-4.6 cm in
five flights at 4x)."""
NO_DELAY_STEADY_M = 0.015
"""Steady RMSE of this circle on a direct link: 1.46 cm real, 1.6 cm fake (docs/method.md#latency)."""
STEADY_BOUND_M = (0.02, 3.0 * NO_DELAY_STEADY_M, 5.0 * NO_DELAY_STEADY_M)
"""What each step must fly: <= 2 cm at 50 ms, within 3x of the direct link at 100 ms and
5x at 200 ms."""
mavlink = mavutil.mavlink


def _wall(vehicle_s: float, speedup: float) -> float:
    return vehicle_s / speedup * 3.0 + 60.0


@pytest.mark.parametrize("kind", AUTOPILOTS)
def test_latency_50_100_200_ms_flies_without_a_limit_cycle(kind, request, tmp_path):
    """No thrust command at a limit after the engagement, and each step's steady RMSE
    (its last 20 s, one circle period) inside its bound."""
    duration_s = STEP_S * len(LATENCY_STEPS_S)
    speedup = SPEEDUP[kind]
    config = write_config(tmp_path, COMPANION_3KG, ALARM_3KG, {"mission": {"circle": {"duration_s": duration_s}}})
    with (
        autopilot(kind, request, tmp_path, WIND_M_S, speedup) as ap,
        MavlinkRelay(("127.0.0.1", ap.port(0)), delay_s=LATENCY_STEPS_S[0] / 2) as relay,
    ):
        run = start_companion(tmp_path, relay.url, config, "--engage", "auto", "--mission", "circle", speedup=speedup)
        try:
            watch = Watch(ground_station(ap, serial=1), run)
            watch.stream(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10.0)
            # the companion's TRACKING begins at 1.9 m of its 2 m take-off
            watch.until(lambda t, m: m.get_type() == "GLOBAL_POSITION_INT" and m.relative_alt > 1900)
            steps_at = [watch.t]
            for latency_s in LATENCY_STEPS_S[1:]:
                watch.until_time(steps_at[-1] + STEP_S)
                relay.delay_s = latency_s / 2
                steps_at.append(watch.t)
            assert run.wait(timeout_s=_wall(duration_s, speedup)) == 0, run.output[-2000:]
        finally:
            run.kill()
    assert relay.error is None, relay.error
    c = run.cycles()
    limits = load_config(config).limits
    t0 = c["time_s"][c["state"] == "TRACKING"][0]
    assert abs(t0 - steps_at[0]) < 1.0, (t0, steps_at)
    thrust = c["cmd_thrust_n"][window(c, t0, t0 + duration_s)]
    assert thrust.min() > limits.thrust_min_n + 1.0 and thrust.max() < limits.thrust_max_n - 1.0, (
        thrust.min(),
        thrust.max(),
    )
    err = xy_error(c)
    ends = [*steps_at[1:], t0 + duration_s]
    steady = [
        float(np.sqrt(np.mean(err[window(c, start + STEADY_FROM_S, end)] ** 2))) for start, end in zip(steps_at, ends)
    ]
    assert all(s <= bound for s, bound in zip(steady, STEADY_BOUND_M)), steady
    assert run.summary["outcome"].startswith("landed"), run.summary
    assert not [e for e in run.events() if "latency" in e["text"]], "landed for latency"


@pytest.mark.real_sitl
def test_latency_400_ms_is_refused_before_engaging(request, tmp_path, kind="real"):
    """400 ms of round trip from the start: above link.latency_max_s, the companion does
    not engage and says why (the fake's own refusal: tests/test_app_latency_guard.py).
    At the tier's speed-up: a host's stall only adds to the latency refused."""
    from conftest import REAL_SITL_SPEEDUP

    # the EKF is healthy at ~42 s of vehicle time; from then on only the latency stands in the way
    config = write_config(tmp_path, COMPANION_3KG, ALARM_3KG, {"supervisor": {"healthy_timeout_s": 50.0}})
    with (
        autopilot(kind, request, tmp_path, WIND_M_S, REAL_SITL_SPEEDUP) as ap,
        MavlinkRelay(("127.0.0.1", ap.port(0)), delay_s=0.2) as relay,
    ):
        run = start_companion(
            tmp_path, relay.url, config, "--engage", "auto", "--mission", "circle", speedup=REAL_SITL_SPEEDUP
        )
        try:
            assert run.wait(timeout_s=120.0) != 0, run.output[-2000:]
        finally:
            run.kill()
    reason = run.summary["outcome"]
    measured = re.search(r"link latency (\d+) ms above link.latency_max_s (\d+) ms: not engaging", reason)
    assert measured and 400 <= int(measured.group(1)) and int(measured.group(2)) < 400, reason
    assert not any(e["text"].startswith("WAITING_HEALTHY -> ENGAGING") for e in run.events())
