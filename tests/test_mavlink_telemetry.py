"""Telemetry decoding and its sanity checks: bad samples are rejected, not flown."""

from __future__ import annotations

import math

import pytest

from stwind_companion.mavlink import TelemetryChecks, TelemetryDecoder
from stwind_companion.mavlink.link import mavutil

mav = mavutil.mavlink
CHECKS = TelemetryChecks(
    max_attitude_age_s=0.1, max_position_jump_m=2.0, max_velocity_m_s=30.0, position_reset_samples=5
)


def att(t_ms, roll=0.0, pitch=0.0, yaw=0.0):
    return mav.MAVLink_attitude_message(t_ms, roll, pitch, yaw, 0.01, 0.02, 0.03)


def lpn(t_ms, x=0.0, y=0.0, z=-2.0, vx=0.0, vy=0.0, vz=0.0):
    return mav.MAVLink_local_position_ned_message(t_ms, x, y, z, vx, vy, vz)


def hb(mode, armed=False, mav_type=2):
    return mav.MAVLink_heartbeat_message(mav_type, 3, 1 | 16 | 64 | (128 if armed else 0), mode, 3, 3)


def feed(decoder, msgs):
    return [s for m in msgs if (s := decoder.handle(m, 0.0)) is not None]


def test_sample_uses_newest_attitude_and_time_boot_ms():
    d = TelemetryDecoder(CHECKS)
    out = feed(
        d, [att(1000, 0.1), lpn(1000, 1.0, 2.0, -3.0, 0.5), att(1020, 0.2, -0.1, 1.5), lpn(1020, 1.01, 2.0, -3.0, 0.5)]
    )
    assert len(out) == 2
    s = out[1]
    assert s.state.time_s == pytest.approx(1.02) and s.dt_s == pytest.approx(0.02)
    assert (s.state.roll, s.state.pitch, s.state.yaw) == (0.2, -0.1, 1.5)
    assert s.state.body_rates == (0.01, 0.02, 0.03)
    assert s.state.position_ned == (1.01, 2.0, -3.0)


def test_nan_attitude_is_rejected_and_stale_attitude_blocks_samples():
    d = TelemetryDecoder(CHECKS)
    feed(d, [att(1000), lpn(1000)])
    out = feed(d, [att(1020, math.nan), lpn(1020), att(1040, 0.0, math.inf), lpn(1040)])
    assert len(out) == 2  # the last good attitude (t=1.0) is still within 0.1 s
    out = feed(d, [att(1060, math.nan)] + [lpn(t) for t in (1120, 1140)])
    assert out == []
    assert d.rejected["attitude not finite"] == 3 and d.rejected["no fresh attitude"] == 2
    assert d.attitude.time_s == pytest.approx(1.0)


def test_non_finite_absurd_and_old_samples_rejected():
    d = TelemetryDecoder(CHECKS)
    feed(d, [att(1000), lpn(1000)])
    out = feed(d, [att(1020), lpn(1020, x=math.nan), lpn(1020, vx=1e6), lpn(1000), lpn(1020)])
    assert [s.state.time_s for s in out] == [pytest.approx(1.02)]
    assert d.rejected["position not finite"] == 1 and d.rejected["absurd velocity"] == 1
    assert d.rejected["not newer than the previous sample"] == 1


def test_single_jump_rejected_persistent_jump_becomes_a_position_reset():
    d = TelemetryDecoder(CHECKS)
    msgs = []
    for k in range(10):
        t = 1000 + 20 * k
        msgs += [att(t), lpn(t, x=0.01 * k, vx=0.5)]
    assert len(feed(d, msgs)) == 10
    # a 100 m spike for one sample: rejected, the next normal sample accepted
    assert feed(d, [att(1200), lpn(1200, x=100.0, vx=0.5)]) == []
    assert d.rejected["position jump"] == 1
    assert len(feed(d, [att(1220), lpn(1220, x=0.12, vx=0.5)])) == 1
    # a persistent 100 m offset (EKF reset): accepted after 5 consistent samples, offset reported
    out = []
    for k in range(6):
        t = 1240 + 20 * k
        out += feed(d, [att(t), lpn(t, x=100.13 + 0.01 * k, vx=0.5)])
    assert len(out) == 2
    reset = out[0].position_reset_ned
    assert reset[0] == pytest.approx(100.0, abs=0.02) and reset[1:] == (0.0, 0.0)
    assert out[1].position_reset_ned == (0.0, 0.0, 0.0)


def test_heartbeat_status_counts_and_ignores_other_components():
    d = TelemetryDecoder(CHECKS)
    feed(d, [hb(4, armed=True), hb(0, mav_type=6), hb(5, armed=True, mav_type=18)])
    assert d.heartbeat_count == 1
    assert d.status.mode == "GUIDED" and d.status.guided and d.status.armed
    feed(d, [hb(20)])
    assert d.status.guided and not d.status.armed and d.heartbeat_count == 2


def test_ekf_health_flags():
    d = TelemetryDecoder(CHECKS)
    assert not d.ekf_healthy(831)
    d.handle(mav.MAVLink_ekf_status_report_message(831 & ~8, 0, 0, 0, 0, 0), 0.0)
    assert not d.ekf_healthy(831)
    d.handle(mav.MAVLink_ekf_status_report_message(831, 0, 0, 0, 0, 0), 0.0)
    assert d.ekf_healthy(831)
    d.handle(mav.MAVLink_ekf_status_report_message(831 | 1024, 0, 0, 0, 0, 0), 0.0)
    assert not d.ekf_healthy(831)


def test_reboot_restarts_the_time_base():
    d = TelemetryDecoder(CHECKS)
    feed(d, [att(60000), lpn(60000)])
    out = feed(d, [att(1000), lpn(1000)])
    assert len(out) == 1 and out[0].dt_s is None
