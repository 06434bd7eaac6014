"""The fake ArduCopter's vehicle-side logic in-process (sitl.autopilot).

Message decoding rules, parameters, angle boost, and the modes a pilot would use
without a companion (LOITER, BRAKE, ALT_HOLD, RTL, LAND in a strong wind), flown on the
real plant in sim time with no I/O.
"""

from __future__ import annotations

import math

import pytest
from sitl_client import fast_config

from sitl.autopilot import Firmware, Mode, ParameterWind
from sitl.autopilot.guided import (
    AttitudeTarget,
    PositionTarget,
    Rejected,
    decode_attitude_target,
    decode_position_target,
)
from sitl.autopilot.motors import angle_boost
from sitl.autopilot.params import AutopilotParameters
from sitl.config import load_sitl_config
from sitl.plant import SimulatedQuadrotor
from stwind_companion import frames

LEVEL = (1.0, 0.0, 0.0, 0.0)


def _decode(mask=7, q=LEVEL, thrust=0.5, as_thrust=False):
    return decode_attitude_target(mask, q, (0.0, 0.0, 0.0), thrust, as_thrust, 2.5, 1.5)


def test_attitude_target_decoding_follows_arducopter():
    assert _decode(thrust=0.5).climb_rate_m_s == 0.0
    assert _decode(thrust=1.0).climb_rate_m_s == pytest.approx(2.5)  # WPNAV_SPEED_UP
    assert _decode(thrust=0.0).climb_rate_m_s == pytest.approx(-1.5)  # WPNAV_SPEED_DN
    assert _decode(thrust=0.6).climb_rate_m_s == pytest.approx(0.5)
    assert _decode(thrust=7.0).climb_rate_m_s == pytest.approx(2.5)  # constrained to [0, 1]
    t = _decode(thrust=0.42, as_thrust=True)
    assert isinstance(t, AttitudeTarget) and t.use_thrust and t.thrust == 0.42
    assert _decode(thrust=-0.3, as_thrust=True).thrust == 0.0
    assert isinstance(_decode(mask=64), Rejected)  # THROTTLE_IGNORE
    for partial in (1, 2, 3, 4, 5, 6):
        assert isinstance(_decode(mask=partial), Rejected)  # rates all-or-none
    assert isinstance(_decode(mask=0), AttitudeTarget) and _decode(mask=0).body_rates == (0.0, 0.0, 0.0)
    assert isinstance(_decode(q=(1.0, 0.0, 0.0, 0.04)), Rejected)  # |q|^2 - 1 = 1.6e-3
    assert isinstance(_decode(q=(1.0, 0.0, 0.0, 0.03)), AttitudeTarget)  # 0.9e-3: unit enough
    assert isinstance(_decode(q=(math.nan, 0.0, 0.0, 0.0)), Rejected)
    rates_only = decode_attitude_target(128, (0.0, 0.0, 0.0, 0.0), (0.1, 0.0, 0.0), 0.5, False, 2.5, 1.5)
    assert isinstance(rates_only, AttitudeTarget) and rates_only.quaternion is None
    assert isinstance(decode_attitude_target(128 | 7, LEVEL, (0.0, 0.0, 0.0), 0.5, False, 2.5, 1.5), Rejected)


def test_position_target_decoding_frames_and_masks():
    here, yaw = (10.0, 20.0, -2.0), math.pi / 2
    pos_only = decode_position_target(0b100111111000, 1, (1.0, 2.0, -3.0), (0, 0, 0), (0, 0, 0), 0.3, 0.0, here, yaw)
    assert isinstance(pos_only, PositionTarget) and pos_only.kind == "pos" and pos_only.position_ned == (1.0, 2.0, -3.0)
    assert pos_only.yaw == pytest.approx(0.3) and pos_only.yaw_rate is None
    full = decode_position_target(2048, 1, (1.0, 2.0, -3.0), (0.5, 0.0, 0.0), (0.1, 0.0, 0.0), 0.0, 0.0, here, yaw)
    assert full.kind == "posvelaccel" and full.velocity_ned == (0.5, 0.0, 0.0)
    vel = decode_position_target(0b110111000111, 1, (0, 0, 0), (1.0, 0.0, 0.0), (0, 0, 0), 0.0, 0.0, here, yaw)
    assert vel.kind == "velaccel" and vel.position_ned is None
    # BODY_OFFSET_NED: 1 m forward while heading east is 1 m east of the vehicle.
    body = decode_position_target(0b110111111000, 9, (1.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0), 0.0, 0.0, here, yaw)
    assert body.position_ned == pytest.approx((10.0, 21.0, -2.0))
    assert isinstance(
        decode_position_target(0b110000111000, 1, (1, 2, 3), (0, 0, 0), (0, 0, 0), 0, 0, here, yaw), Rejected
    )
    assert isinstance(
        decode_position_target(2048, 6, (1, 2, 3), (0, 0, 0), (0, 0, 0), 0, 0, here, yaw), Rejected
    )  # global frame
    assert isinstance(
        decode_position_target(0b110111111111, 1, (0, 0, 0), (0, 0, 0), (0, 0, 0), 0, 0, here, yaw), Rejected
    )
    assert isinstance(
        decode_position_target(2048, 1, (math.inf, 0, 0), (0, 0, 0), (0, 0, 0), 0, 0, here, yaw), Rejected
    )


def test_parameters_units_ranges_and_listeners():
    defaults = AutopilotParameters(load_sitl_config())  # ArduCopter 4.7's defaults
    assert defaults.get("ANGLE_MAX") == 3000.0 and defaults.angle_max_deg == 30.0
    assert defaults.hover_throttle_reported == pytest.approx(0.35) and defaults.get("MOT_HOVER_LEARN") == 2
    assert defaults.get("MAV_SYSID") == 1 and "SYSID_THISMAV" not in defaults and defaults.get("MAV3_POSITION") == 0
    params = AutopilotParameters(fast_config())  # the paper vehicle's scenario
    assert params.get("ANGLE_MAX") == 4500.0 and params.angle_max_deg == 45.0
    assert params.hover_throttle_reported == pytest.approx(0.54) and not params.hover_learning
    seen = []
    params.on_change("GUID_TIMEOUT", seen.append)
    assert params.set("GUID_TIMEOUT", 9.0).value == 5.0  # ArduCopter's range 0.1-5 s
    assert seen == [5.0]
    assert params.set("DISARM_DELAY", 3.7).value == 4.0  # integer type
    assert params.set("GUID_TIMEOUT", math.nan) is None and params.get("GUID_TIMEOUT") == 5.0
    assert params.set("NOT_A_PARAM", 1.0) is None
    assert params.set("GUID_OPTIONS", 8).value == 8 and params.thrust_as_thrust


def test_angle_boost_as_arducopter():
    assert angle_boost(0.5, 0.0, 1.0) == 0.5
    assert angle_boost(0.5, math.radians(60.0), 0.5) == pytest.approx(1.0)
    assert angle_boost(0.3, math.radians(30.0), math.cos(math.radians(30.0))) == pytest.approx(
        0.3 / math.cos(math.radians(30.0))
    )
    assert angle_boost(0.05, math.radians(89.0), 1.0) == pytest.approx(0.5)  # cos clamped at 0.1
    assert angle_boost(0.5, 0.0, 0.05) == pytest.approx(0.25)  # inverted factor 10 cos(actual tilt)
    assert angle_boost(0.5, math.radians(40.0), 0.5, enabled=False) == 0.5


def _vehicle(wind=None, airborne=True):
    cfg = fast_config()
    wind = wind if wind is not None else ParameterWind(cfg)
    quad = SimulatedQuadrotor(
        cfg, wind, noise=False, seed=1, initial_position_ned=(0.0, 0.0, -2.0), on_ground=not airborne
    )
    fw = Firmware(cfg, quad, airborne=airborne)
    wind.attach(fw.params)
    return fw, quad, wind


def _run(fw, seconds):
    for _ in range(round(seconds / fw.loop_period_s)):
        fw.step()


def test_loiter_and_brake_stop_and_hold_against_wind():
    fw, quad, wind = _vehicle()
    for mode in (Mode.LOITER, Mode.BRAKE):
        fw.attitude_target(7, frames.quaternion_from_euler(0.0, math.radians(-15.0), 0.0), (0.0, 0.0, 0.0), 0.5)
        _run(fw, 2.0)
        moving = quad.truth.velocity_ned[0]
        assert moving > 2.0
        assert fw.set_mode(mode)
        wind.set_force(4.0, 90.0)
        # init_NE_controller starts the integrators at the lean (drag included): they
        # unwind from it with PSC_NE_VEL_I once stopped, settled in ~10 s
        _run(fw, 10.0)
        stop = quad.truth.position_ned
        _run(fw, 4.0)
        held = quad.truth.position_ned
        assert math.dist(stop, held) < 0.05 and abs(held[2] + 2.0) < 0.1
        assert fw.set_mode(Mode.GUIDED)
        wind.set_force(0.0, 90.0)


def test_alt_hold_keeps_altitude_and_drifts_with_wind():
    fw, quad, wind = _vehicle()
    assert fw.set_mode(Mode.ALT_HOLD)
    wind.set_force(1.0, 90.0)
    _run(fw, 5.0)
    truth = quad.truth
    assert abs(truth.position_ned[2] + 2.0) < 0.05
    assert truth.velocity_ned[1] > 1.0  # level attitude: the wind pushes it east


def test_rtl_climbs_returns_and_lands():
    fw, quad, _ = _vehicle()
    fw.home_ned = (0.0, 0.0, 0.0)
    fw.position_target(0b110111111000, 1, (8.0, 0.0, -2.0), (0, 0, 0), (0, 0, 0), 0.0, 0.0)
    _run(fw, 10.0)
    assert quad.truth.position_ned[0] == pytest.approx(8.0, abs=0.1)
    assert fw.set_mode(Mode.RTL)
    top = 0.0
    for _ in range(60):
        _run(fw, 1.0)
        top = min(top, quad.truth.position_ned[2])
        if not fw.armed:
            break
    assert top == pytest.approx(-fw.params.rtl_alt_m, abs=0.3)  # climbed to RTL_ALT
    assert not fw.armed and quad.on_ground
    assert math.hypot(*quad.truth.position_ned[:2]) < 0.2  # landed at home


def test_land_in_strong_wind_touches_down_but_does_not_disarm():
    """Observed on ArduCopter: past ~15 deg of lean to hold, the land detector never fires."""
    fw, quad, wind = _vehicle()
    wind.set_force(4.5, 90.0)  # needs atan(4.5 / 10.3) = 24 deg
    _run(fw, 5.0)
    assert fw.set_mode(Mode.LAND)
    _run(fw, 15.0)
    assert quad.on_ground and fw.armed and not fw.land_complete
    assert fw.disarm() == 4  # a normal disarm is refused: it does not know it has landed
    calm_fw, calm_quad, _ = _vehicle()
    assert calm_fw.set_mode(Mode.LAND)
    _run(calm_fw, 8.0)
    assert calm_quad.on_ground and not calm_fw.armed


def test_auto_disarm_after_disarm_delay_on_the_ground():
    fw, quad, _ = _vehicle(airborne=False)
    _run(fw, fw.config.autopilot.boot.ekf_position_s + 0.1)
    assert fw.set_mode(Mode.GUIDED) and fw.arm() == 0
    _run(fw, fw.params.disarm_delay_s - 0.5)
    assert fw.armed
    _run(fw, 1.0)
    assert not fw.armed and ("Disarming motors" in [t for _, t in fw.texts])


def test_arming_checks_and_force_arm():
    fw, quad, _ = _vehicle(airborne=False)
    assert fw.arm() == 4 and fw.texts[-1][1] == "Arm: System not initialised"  # before "ArduPilot Ready"
    assert fw.arm(force=True) == 4  # a mandatory check: force cannot skip it
    _run(fw, fw.config.autopilot.boot.ekf_attitude_s + 0.1)
    assert fw.arm() == 4 and fw.texts[-1][1] == "Arm: Gyros inconsistent"  # SITL's IMUs settling
    assert fw.arm(force=True) == 0 and fw.armed  # 2989 / 21196: pre-arm checks skipped
    assert fw.disarm() == 0 and not fw.armed
    assert fw.set_mode(Mode.LAND) and fw.arm(force=True) == 4 and fw.texts[-1][1] == "Arm: Mode not armable"
    assert fw.set_mode(Mode.GUIDED)
    _run(fw, fw.config.autopilot.boot.arm_ready_s)
    assert fw.arm() == 4 and fw.texts[-1][1] == "Arm: Need Position Estimate"
    assert fw.set_mode(Mode.GUIDED_NOGPS) and fw.arm() == 0


def test_mot_thst_hover_stays_stale_unless_learning_is_on():
    fw, quad, _ = _vehicle()
    _run(fw, 20.0)
    assert fw.params.hover_throttle_reported == pytest.approx(0.54)  # MOT_HOVER_LEARN 0: stale
    assert fw.params.set("MOT_HOVER_LEARN", 2) is not None
    _run(fw, 30.0)
    learned = fw.params.hover_throttle_reported
    assert abs(learned - quad.hover_throttle) < 0.1 * abs(0.54 - quad.hover_throttle)  # ~95 % of the way in 3 TC


def test_velocity_target_times_out_after_guid_timeout():
    fw, quad, _ = _vehicle()
    fw.position_target(0b110111000111, 1, (0, 0, 0), (1.0, 0.0, 0.0), (0, 0, 0), 0.0, 0.0)  # velocity only
    _run(fw, 2.5)
    assert quad.truth.velocity_ned[0] == pytest.approx(1.0, abs=0.05)
    _run(fw, 3.5)  # GUID_TIMEOUT 3 s after the target: velocity target zeroed
    assert abs(quad.truth.velocity_ned[0]) < 0.05 and fw.mode == Mode.GUIDED


def test_sim_gps_glitch_inside_the_gate_is_fused():
    """SIM_GPS1_GLTCH_X of 1 m (degrees of latitude), on the ground with the EKF using
    GPS: inside EKF3's gate, so the estimate follows it as measured on the real SITL
    (0.57 m after 0.5 s, 0.86 m after 1 s, 0.96 m after 1.5 s), no glitch flag, and
    back when it ends."""
    fw, quad, _ = _vehicle(airborne=False)
    _run(fw, fw.config.autopilot.boot.ekf_position_s + 1.0)
    x0 = fw.estimate().position_ned[0]
    assert fw.params.set("SIM_GPS1_GLTCH_X", math.degrees(1.0 / 6378100.0)) is not None
    moved = []
    for _ in range(3):
        _run(fw, 0.5)
        moved.append(fw.estimate().position_ned[0] - x0)
    assert moved == pytest.approx([0.57, 0.86, 0.96], abs=0.06)
    assert not fw.ekf_report.flags & 32768 and quad.truth.position_ned[0] == pytest.approx(0.0, abs=1e-6)
    fw.params.set("SIM_GPS1_GLTCH_X", 0.0)
    _run(fw, 3.0)
    assert fw.estimate().position_ned[0] - x0 == pytest.approx(0.0, abs=0.05)
