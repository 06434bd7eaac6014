"""LoopLatency: TIMESYNC answers give the loop latency in vehicle time; missing answers
bound it from below, so a stalled uplink shows before any answer comes back."""

from __future__ import annotations

import pytest

from stwind_companion.mavlink.latency import LoopLatency


def answer(lat: LoopLatency, token: int, at_s: float) -> float | None:
    return lat.on_timesync(int(at_s * 1e9), token)


def test_answers_give_the_median_in_vehicle_time():
    lat = LoopLatency()
    for k, delay in enumerate((0.010, 0.030, 0.020)):
        token = lat.new_probe(10.0 + k)
        assert answer(lat, token, 10.0 + k + delay) == pytest.approx(delay)
    assert lat.median_s == pytest.approx(0.020)
    assert lat.on_timesync(0, 123) is None  # the autopilot's own request, not an answer
    assert answer(lat, 999, 11.0) is None  # not our probe


def test_one_lost_answer_is_no_stall_two_missing_bound_the_latency():
    lat = LoopLatency()
    t0 = lat.new_probe(1.0)
    answer(lat, t0, 1.006)
    assert lat.estimate_s(5.0) == pytest.approx(0.006)
    lat.new_probe(2.0)  # its answer is lost
    assert lat.overdue_s(5.0) == 0.0 and lat.estimate_s(5.0) == pytest.approx(0.006)
    assert lat.oldest_unanswered_s(5.0) == pytest.approx(3.0)
    t2 = lat.new_probe(3.0)
    answer(lat, t2, 3.006)  # answered: the lost one no longer counts
    assert lat.oldest_unanswered_s(5.0) == 0.0 and lat.overdue_s(5.0) == 0.0
    lat.new_probe(4.0)  # the uplink stalls from here
    lat.new_probe(4.1)
    assert lat.overdue_s(4.35) == pytest.approx(0.35)
    assert lat.estimate_s(4.35) == pytest.approx(0.35)
    assert lat.median_s == pytest.approx(0.006)  # the answers themselves are unchanged
