"""Flying the fake ArduCopter over MAVLink in lock-step: attitude targets, position targets,
the paper-circle against real ArduCopter's figures, and the speed of the clocks.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from sitl_client import Client, fast_config, fly, latest, mavlink

from sitl.autopilot import ParameterWind
from sitl.config import load_sitl_config
from sitl.server import FakeAutopilot
from stwind_companion import frames
from stwind_companion.trajectory import Circle

LEVEL = (1.0, 0.0, 0.0, 0.0)
SITL_3KG = Path(__file__).resolve().parent.parent / "config" / "vehicles" / "sitl-plus-3kg.yaml"
REAL_ARDUCOPTER_CIRCLE = {
    # SIM_WIND_SPD m/s: (hold tilt deg, figures); 0 and 5 from the flights' own summaries
    # (data/arducopter-sitl/calm, w5: flight.json), 9.2 from the reference table
    0.0: (0.2, {"mse_x": 0.00945, "mse_y": 0.0020, "steady_rmse": 0.0619}),
    5.0: (11.6, {"mse_x": 0.0093, "mse_y": 0.00872, "steady_rmse": 0.1043}),
    9.2: (26.1, {"mse_x": 0.0101, "mse_y": 0.0163, "steady_rmse": 0.138}),
}
"""ArduCopter's own position controller on paper-circle, SITL's 3 kg "+" frame, wind from
the west at full strength (SIM_WIND_T 1)."""


def q_euler(roll_deg: float = 0.0, pitch_deg: float = 0.0, yaw_deg: float = 0.0):
    return frames.quaternion_from_euler(math.radians(roll_deg), math.radians(pitch_deg), math.radians(yaw_deg))


@pytest.fixture
def hovering():
    """Hovering at (0, 0, -2) in GUIDED, lock-step, LOCAL_POSITION_NED at 50 Hz."""
    fa = FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], lockstep=True, airborne=True).start()
    c = Client(fa.port)
    assert c.set_rate(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50) == mavlink.MAV_RESULT_ACCEPTED
    yield fa, c
    c.close()
    fa.stop()
    assert fa.error is None


def _stream(c, duration_s, q, thrust, type_mask=7):
    return fly(c, duration_s, lambda t, m: c.attitude(q, thrust, type_mask))


def _mean_vz(samples, t_from):
    return float(np.mean([m.vz for t, m in samples if t >= t_from]))


def test_thrust_is_climb_rate_by_default(hovering):
    fa, c = hovering
    held = _stream(c, 4.0, LEVEL, 0.5)
    assert abs(held[-1][1].z - held[0][1].z) < 0.02
    assert _mean_vz(_stream(c, 4.0, LEVEL, 0.6), 2.0) == pytest.approx(-0.5, abs=0.03)  # (0.6-0.5)*2*2.5 m/s up
    assert _mean_vz(_stream(c, 4.0, LEVEL, 0.4), 2.0) == pytest.approx(0.3, abs=0.03)  # (0.5-0.4)*2*1.5 m/s down
    assert fa.firmware.mode.name == "GUIDED" and fa.lockstep_timeouts == 0


def test_thrust_as_thrust_with_guid_options_8(hovering):
    fa, c = hovering
    c.mav.param_set_send(1, 1, b"GUID_OPTIONS", 8, mavlink.MAV_PARAM_TYPE_INT32)
    assert c.recv("PARAM_VALUE", 2.0, lambda m: m.param_id == "GUID_OPTIONS").param_value == 8
    hover = fa.plant.hover_throttle  # the true 0.49, not MOT_THST_HOVER's 0.54
    held = _stream(c, 3.0, LEVEL, hover)
    assert abs(held[-1][1].vz) < 0.1 and abs(held[-1][1].z - held[0][1].z) < 0.1
    # Angle boost divides by cos(target tilt): at 20 deg of pitch the same value still
    # holds altitude (docs/method.md#thrust-mapping: the companion sends T cos(tilt) / T_max = hover here).
    tilted = _stream(c, 2.0, q_euler(pitch_deg=-20.0), hover)
    assert abs(tilted[-1][1].vz) < 0.15 and tilted[-1][1].vx > 2.0
    _stream(c, 3.0, LEVEL, hover)
    reported = fa.firmware.params.get("MOT_THST_HOVER")
    climb = _stream(c, 2.0, LEVEL, reported)  # a companion trusting MOT_THST_HOVER climbs
    assert climb[-1][1].vz < -0.8
    more = _stream(c, 1.0, LEVEL, 0.7)
    assert more[-1][1].vz < climb[-1][1].vz - 1.0


def test_tilt_accelerates_in_the_right_ned_direction(hovering):
    fa, c = hovering
    north = _stream(c, 1.5, q_euler(pitch_deg=-10.0), 0.5)[-1][1]  # nose down
    assert north.vx > 1.0 and abs(north.vy) < 0.1 and abs(north.vz) < 0.1
    _stream(c, 3.0, q_euler(pitch_deg=10.0), 0.5)
    east = _stream(c, 1.5, q_euler(roll_deg=10.0), 0.5)[-1][1]  # right wing down
    assert east.vy > 1.0
    yawed = _stream(c, 3.0, q_euler(pitch_deg=-10.0, yaw_deg=90.0), 0.5)[-1][1]  # heading east, nose down
    assert yawed.vy - east.vy > 1.0


def test_malformed_targets_make_it_hold(hovering):
    fa, c = hovering
    _stream(c, 1.0, q_euler(pitch_deg=-10.0), 0.5)
    for mask, q in (
        (64, LEVEL),
        (0b011, LEVEL),
        (7, (0.9, 0.0, 0.0, 0.0)),
    ):  # THROTTLE_IGNORE, partial rates, non-unit q
        before = fa.firmware.rejected_targets
        c.attitude(q, 0.5, mask)
        assert (
            c.wait_heartbeat(lambda m: fa.firmware.rejected_targets == before + 1 and m.base_mode & 8, 3.0) is not None
        )
    t0 = fa.firmware.time_boot_s
    fa.wait_sim_time(t0 + 6.0, 10.0)
    samples = [latest(c, "LOCAL_POSITION_NED") for _ in range(3)]
    assert max(math.sqrt(m.vx**2 + m.vy**2 + m.vz**2) for m in samples) < 0.05  # stopped and holding
    spread = max(abs(a.x - b.x) + abs(a.y - b.y) for a in samples for b in samples)
    assert spread < 0.01 and fa.firmware.mode.name == "GUIDED"


def test_guid_timeout_levels_and_keeps_mode():
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=10.0, airborne=True) as fa:
        c = Client(fa.port)
        c.set_rate(mavlink.MAVLINK_MSG_ID_ATTITUDE, 20)
        t0 = fa.firmware.time_boot_s
        while fa.firmware.time_boot_s < t0 + 1.0:
            c.attitude(q_euler(pitch_deg=-10.0), 0.5)
            time.sleep(0.005)
        t_last = fa.firmware.time_boot_s
        z_last = fa.plant.truth.position_ned[2]
        still = c.recv("ATTITUDE", 3.0, lambda m: m.time_boot_ms / 1000.0 > t_last + 2.5)
        assert still.pitch < math.radians(-8.0)  # the last target is kept for GUID_TIMEOUT (3 s)
        level = c.recv("ATTITUDE", 3.0, lambda m: m.time_boot_ms / 1000.0 > t_last + 5.0)
        assert abs(level.pitch) < math.radians(1.0) and abs(level.roll) < math.radians(1.0)
        assert c.conn.flightmode == "GUIDED" and abs(fa.plant.truth.position_ned[2] - z_last) < 0.15
        c.close()


def test_guided_nogps_takeoff_by_climb_rate_targets():
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], lockstep=True) as fa:
        c = Client(fa.port)
        assert c.set_mode(20) == mavlink.MAV_RESULT_ACCEPTED
        assert fa.wait_sim_time(fa.config.autopilot.boot.ekf_position_s + 0.1)
        assert c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_ACCEPTED
        c.set_rate(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50)
        samples = _stream(c, 6.0, LEVEL, 0.7)  # climb at (0.7-0.5)*2*2.5 = 1 m/s
        assert samples[-1][1].z < -2.0 and _mean_vz(samples, 5.0) == pytest.approx(-1.0, abs=0.05)
        c.close()


def _circle_errors(samples, circle):
    rows = []
    for t, m in samples:
        p = circle.reference(t).position_ned
        rows.append((t, m.x - p[0], m.y - p[1]))
    a = np.array(rows)
    e = np.hypot(a[:, 1], a[:, 2])
    steady = a[:, 0] > 15.0
    return {
        "mse_x": float(np.mean(a[:, 1] ** 2)),
        "mse_y": float(np.mean(a[:, 2] ** 2)),
        "steady_rmse": float(np.sqrt(np.mean(e[steady] ** 2))),
    }


def _fly_circle(fa, c, on_sample=None):
    """Position targets with velocity and acceleration feed-forward, one per
    LOCAL_POSITION_NED (the caller requests it at 25 Hz), 40 s."""
    circle = Circle(origin_ned=(0.0, 0.0, -2.0))

    def setpoint(t, msg):
        if on_sample is not None:
            on_sample(t)
        c.position(circle.reference(t))

    samples = fly(c, 40.0, setpoint)
    return _circle_errors(samples, circle)


def test_paper_circle_spec_scenario_5n_ramp(capsys):
    """paper-circle (docs/method.md#scenarios-and-metrics): 5 N along +y ramped in over 2 s from t = 5 s (force wind)."""
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], lockstep=True, airborne=True) as fa:
        c = Client(fa.port)
        assert c.set_rate(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 25) == mavlink.MAV_RESULT_ACCEPTED
        started = []

        def ramp(t):
            if t >= 5.0 and not started:
                started.append(t)
                fa.call(lambda: fa.wind.push.set((0.0, 5.0, 0.0), fa.plant.time_s, 2.0))

        figures = _fly_circle(fa, c, ramp)
        c.close()
    with capsys.disabled():
        print(f"\npaper-circle 5 N ramp, ArduCopter-like pid: {figures}")
    # The ramp pushes the PID cascade off by over a metre (real ArduCopter was only
    # measured in steady wind): MSE y is dominated by it; steady state is comparable.
    assert 0.02 < figures["mse_y"] < 0.3 and figures["mse_x"] < 0.03
    assert figures["steady_rmse"] == pytest.approx(
        REAL_ARDUCOPTER_CIRCLE[9.2][1]["steady_rmse"], rel=0.5
    )  # 26 deg of lean


_CIRCLES: dict = {}
CALM_Y_GAP = (
    "calm: the fake flies 2.0 cm behind and 2.9 cm outside the circle where the real "
    "one flies 4.3 / 4.2 cm (its velocity loop lags 45 ms on the circle, the fake's 21 ms; "
    "drag and PSC gains are the same): MSE y 0.0009 vs 0.0020"
)


def _native_circle(wind_m_s: float) -> tuple[float, dict]:
    """The reference flights' protocol on the vehicle they were flown with (SITL's 3 kg
    frame preset): steady wind from the west, 10 s of position hold in it, then the
    circle; EKF-like noise on; errors from LOCAL_POSITION_NED as the reference script
    measured them. One flight per wind, shared by its figures."""
    if wind_m_s not in _CIRCLES:
        cfg = load_sitl_config(SITL_3KG)
        wind = ParameterWind(cfg, speed_m_s=wind_m_s, from_deg=270.0)
        with FakeAutopilot(cfg, ["udpin:127.0.0.1:0"], lockstep=True, airborne=True, noise=True, wind=wind) as fa:
            fa.call(lambda: fa.firmware.params.set("SIM_WIND_T", 1))  # full strength at 2 m, as flown on the real SITL
            c = Client(fa.port)
            assert c.set_rate(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 25) == mavlink.MAV_RESULT_ACCEPTED
            hold = Circle(radius_m=0.0, origin_ned=(0.0, 0.0, -2.0))
            held = []

            def hold_and_measure(t, m):
                if t >= 10.0:  # the last sample: the vehicle waits for this answer, read it now
                    truth = fa.call(lambda: fa.plant.truth)
                    held.append(math.degrees(frames.tilt_angle(truth.roll, truth.pitch)))
                c.position(hold.reference(t))

            fly(c, 10.0, hold_and_measure)
            tilt = held[0]
            _CIRCLES[wind_m_s] = (tilt, _fly_circle(fa, c))
            c.close()
        # every sample answered: the flight is the same on any machine, at any load
        assert fa.lockstep_timeouts == 0
    return _CIRCLES[wind_m_s]


@pytest.mark.parametrize(
    "wind_m_s, key",
    [
        pytest.param(w, k, marks=pytest.mark.xfail(strict=True, reason=CALM_Y_GAP))
        if (w, k) == (0.0, "mse_y")
        else (w, k)
        for w in sorted(REAL_ARDUCOPTER_CIRCLE)
        for k in ("tilt", "mse_x", "mse_y", "steady_rmse")
    ],
)
def test_paper_circle_matches_real_arducopter(wind_m_s, key):
    """ArduCopter's own position controller flying the circle with position targets on
    the fake, within 50 % of the real firmware's figures (the hold tilt within 1.5 deg).

    (Flown with the paper's 1.05 kg vehicle at the same 26 deg of lean, MSE y came out
    0.025, 55 % over: a lighter, less inert vehicle with another drag is not the frame
    the real figures belong to.)"""
    tilt, figures = _native_circle(wind_m_s)
    tilt_real, real = REAL_ARDUCOPTER_CIRCLE[wind_m_s]
    if key == "tilt":
        assert tilt == pytest.approx(tilt_real, abs=1.5)
    else:
        assert figures[key] == pytest.approx(real[key], rel=0.5), (figures, real)


def test_lockstep_is_fast_and_repeatable_and_speedup_is_paced(capsys):
    def forty_seconds():
        with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], lockstep=True, airborne=True, noise=True) as fa:
            c = Client(fa.port)
            c.set_rate(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50)
            wall0 = time.perf_counter()
            samples = fly(c, 40.0, lambda t, m: c.attitude(q_euler(pitch_deg=-2.0 if t < 20 else 2.0), 0.5))
            wall = time.perf_counter() - wall0
            c.close()
            return wall, [(round(t, 3), m.x, m.y, m.z) for t, m in samples], fa.lockstep_timeouts

    wall, run1, timeouts = forty_seconds()
    assert wall < 20.0 and timeouts == 0
    _, run2, _ = forty_seconds()
    assert run1 == run2  # bit for bit: the same samples at the same sim times
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=10.0) as fa:
        t0, w0 = fa.firmware.time_boot_s, time.perf_counter()
        assert fa.wait_sim_time(t0 + 5.0)
        speedup_rtf = (fa.firmware.time_boot_s - t0) / (time.perf_counter() - w0)
    assert speedup_rtf == pytest.approx(10.0, rel=0.15)
    with capsys.disabled():
        print(
            f"\nreal-time factors: lock-step {40.0 / wall:.1f}x (40 s in {wall:.2f} s wall, companion at 50 Hz), speed-up 10 -> {speedup_rtf:.2f}x"
        )
