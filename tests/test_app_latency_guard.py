"""The companion against a slow link: it measures the loop latency by TIMESYNC in vehicle
time, will not engage above ``link.latency_max_s`` and lands when the link grows slow in
flight (docs/method.md#latency). Against the fake autopilot's link latency fault."""

from __future__ import annotations

import re

import pytest
from app_flight import Run, e2e_config

pytestmark = pytest.mark.slow


def flown(run) -> list[tuple[str, str]]:
    """The states and reasons, without the LINK_LOST a stall of this busy host shows at
    5x (the vehicle's clock had no gap, and the flight went on unchanged)."""
    out = []
    for state, reason in run.states:
        if reason == "host stall, not a link loss":
            out.pop()  # its LINK_LOST
        else:
            out.append((state, reason))
    return out


def test_latency_is_measured_and_a_slow_link_in_flight_lands(tmp_path):
    # the 200 ms of the slow link against a limit well above what a busy machine adds at 5x
    cfg = e2e_config(mission={"hover": {"duration_s": 30.0}}, link={"latency_max_s": 0.15})
    marks = {}

    def slow_down(run):
        sup = run.flight.supervisor
        if (
            "baseline_s" not in marks
            and sup.mission_start_s is not None
            and sup.vehicle_time_s > sup.mission_start_s + 5.0
        ):
            marks["baseline_s"] = sup.decoder.latency.median_s
            marks["slowed_at_s"] = sup.vehicle_time_s
            run.autopilot.faults.latency_s = 0.1  # each way, from now on

    run = Run(tmp_path, cfg, mission="hover", speedup=5.0, on_cycle=slow_down)
    sup = run.flight.supervisor
    assert marks["baseline_s"] is not None and marks["baseline_s"] < 0.1, marks
    # the 200 ms added, on top of the companion's own turnaround; that turnaround is host
    # time scaled by the 5x speed-up, and moves with what else takes the cores (0.005 to
    # 0.07 s seen, before as after the slow-down)
    assert 0.2 - 0.01 <= sup.decoder.latency.median_s <= 0.2 + 0.1
    states = flown(run)
    assert [s for s, _ in states][:3] == ["WAITING_HEALTHY", "TRACKING", "LANDING"], run.states
    landing_reason = states[2][1]
    assert landing_reason.startswith("link latency") and "link.latency_max_s 150 ms" in landing_reason
    assert run.outcome.land_confirmed_time_s is not None
    # it landed within seconds of the slow-down, long before the mission's end
    assert run.outcome.land_requested_time_s - marks["slowed_at_s"] < 8.0


def test_a_slow_link_is_refused_before_engaging(tmp_path):
    cfg = e2e_config(
        supervisor={"engage": "auto", "healthy_timeout_s": 30.0},
        autopilot={"faults": {"latency_s": 0.1}},
        link={"latency_max_s": 0.15},
    )
    run = Run(tmp_path, cfg, mission="hover", speedup=5.0, airborne=False)
    assert [s for s, _ in run.states] == ["WAITING_HEALTHY", "DONE"]
    assert not run.outcome.ok
    measured = re.search(r"link latency (\d+) ms above link.latency_max_s 150 ms: not engaging", run.outcome.reason)
    # 200 ms of link plus the companion's own turnaround, scaled by the 5x speed-up
    assert measured and 195 <= int(measured.group(1)) <= 260, run.outcome.reason
    assert run.autopilot.handler.setpoints == 0


def test_a_stalled_uplink_lands_within_two_seconds(tmp_path):
    """Telemetry keeps coming but nothing reaches the autopilot (a radio whose uplink
    died): no TIMESYNC answer returns, and once the missing answers prove the uplink
    silent for link.timeout_s (0.5 s) the companion lands: within the next periodic probe
    (1 s), that, and the quick probes' own spacing; its LAND gets through once the uplink
    is back."""
    cfg = e2e_config(mission={"hover": {"duration_s": 30.0}}, link={"latency_max_s": 0.15})
    marks = {}

    def stall(run):
        sup, faults = run.flight.supervisor, run.autopilot.faults
        t = sup.vehicle_time_s
        if "stalled_at_s" not in marks and sup.mission_start_s is not None and t > sup.mission_start_s + 5.0:
            marks["stalled_at_s"] = t
            faults.drop_in_fraction = 1.0
        elif "stalled_at_s" in marks and faults.drop_in_fraction and t > marks["stalled_at_s"] + 3.0:
            faults.drop_in_fraction = 0.0

    run = Run(tmp_path, cfg, mission="hover", speedup=5.0, on_cycle=stall)
    states = flown(run)
    assert [s for s, _ in states][:3] == ["WAITING_HEALTHY", "TRACKING", "LANDING"], run.states
    assert states[2][1].startswith("link latency"), run.states
    assert 0.5 < run.outcome.land_requested_time_s - marks["stalled_at_s"] < 2.5
    assert run.outcome.land_confirmed_time_s is not None
    assert run.flight.supervisor.decoder.latency.median_s < 0.1  # the answers never showed it
