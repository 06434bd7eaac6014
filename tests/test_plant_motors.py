"""Mixer, ESC thrust curve and motor lag (docs/method.md#plant, docs/method.md#thrust-mapping)."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from sitl.config import load_sitl_config
from sitl.plant.motors import Mixer, Motors, ThrustCurve

CONFIG = load_sitl_config()
VEHICLE = CONFIG.vehicle
PLUS = Mixer(VEHICLE)
X = Mixer(dataclasses.replace(VEHICLE, frame="x"))
F_MAX = VEHICLE.thrust_coefficient_n_s2 * VEHICLE.max_rotor_speed_rad_s**2
ARM = VEHICLE.arm_length_m
KAPPA = VEHICLE.torque_coefficient_n_m_s2 / VEHICLE.thrust_coefficient_n_s2

thrust = st.floats(0.0, F_MAX, allow_nan=False)


def test_plus_mixer_is_the_spec_formula_with_frd_signs():
    f1, f2, f3, f4 = 1.0, 2.0, 3.5, 4.25
    t, tx, ty, tz = PLUS.wrench((f1, f2, f3, f4))
    assert t == pytest.approx(f1 + f2 + f3 + f4)
    assert tx == pytest.approx((f4 - f2) * ARM)  # left rotor up: right wing down
    assert ty == pytest.approx((f3 - f1) * ARM)  # front rotor up: nose up
    assert tz == pytest.approx(KAPPA * ((f1 + f3) - (f2 + f4)))  # 1 and 3 turn the nose right


def test_x_mixer_signs():
    base = (2.0,) * 4
    _, tx0, ty0, tz0 = X.wrench(base)
    assert (tx0, ty0, tz0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    # rotor 3 is front-left: more thrust rolls right wing down and pitches nose up
    _, tx, ty, tz = X.wrench((2.0, 2.0, 3.0, 2.0))
    assert tx == pytest.approx(ARM * math.sqrt(0.5)) and ty == pytest.approx(ARM * math.sqrt(0.5))
    assert tz == pytest.approx(-KAPPA)  # rotor 3 spins clockwise seen from above


@settings(max_examples=300, deadline=None)
@given(st.sampled_from([PLUS, X]), thrust, thrust, thrust, thrust)
def test_mixer_inverts_over_the_feasible_set(mixer, f1, f2, f3, f4):
    wrench = mixer.wrench((f1, f2, f3, f4))
    back = mixer.motor_thrusts(*wrench)
    assert back == pytest.approx((f1, f2, f3, f4), abs=1e-9 * F_MAX)
    assert mixer.wrench(back) == pytest.approx(wrench, abs=1e-9 * F_MAX)


@settings(max_examples=300, deadline=None)
@given(st.floats(-5.0, 40.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-1.0, 1.0))
def test_saturated_demands_stay_in_range_and_keep_roll_pitch_first(t, tx, ty, tz):
    f = PLUS.motor_thrusts(t, tx, ty, tz)
    lo = PLUS.motor_thrust_min_n
    assert all(lo - 1e-9 <= v <= F_MAX + 1e-9 for v in f)
    _, gx, gy, gz = PLUS.wrench(f)
    limits = PLUS.limits
    if not limits.roll_pitch:  # roll/pitch delivered exactly whenever they fit
        assert (gx, gy) == pytest.approx((tx, ty), abs=1e-9)
    if not limits.yaw and not limits.roll_pitch:
        assert gz == pytest.approx(tz, abs=1e-9)
    rp = [r * tx + p * ty for r, p in zip(PLUS._roll_col, PLUS._pitch_col)]
    c = 0.25 * t
    if lo <= c + min(rp) and c + max(rp) <= F_MAX:  # roll/pitch fit at the demanded collective
        assert sum(f) <= max(t, 0.0) + 1e-9  # so yaw never raised it
        assert abs(gz) <= abs(tz) + 1e-12 and math.copysign(1.0, tz) * gz >= -1e-12  # cut, never flipped


def test_yaw_is_cut_before_roll_pitch_and_collective_shifts_last():
    hover = VEHICLE.weight_n
    # roll that fits plus a yaw demand far beyond the headroom
    f = PLUS.motor_thrusts(hover, 0.5, 0.0, 0.5)
    t, tx, ty, tz = PLUS.wrench(f)
    assert PLUS.limits.yaw and not PLUS.limits.roll_pitch
    assert tx == pytest.approx(0.5) and ty == pytest.approx(0.0, abs=1e-12)
    assert 0.0 < tz < 0.5
    assert t == pytest.approx(hover)  # collective kept: yaw alone was cut
    # full throttle with a roll demand: the collective gives way, roll is kept
    f = PLUS.motor_thrusts(4.0 * F_MAX, 0.5, 0.0, 0.0)
    t, tx, _, _ = PLUS.wrench(f)
    assert PLUS.limits.throttle_upper and tx == pytest.approx(0.5)
    assert t == pytest.approx(4.0 * F_MAX - 2.0 * 0.5 / ARM)
    # a roll demand beyond the span is scaled to the full span
    f = PLUS.motor_thrusts(hover, 10.0, 0.0, 0.0)
    assert PLUS.limits.roll_pitch
    assert PLUS.wrench(f)[1] == pytest.approx(F_MAX * ARM)


def test_authority_scale_is_arducopter_normalised_mixer():
    # an output of 1 moves each active rotor by half its range: F_max * l for "+" roll
    assert PLUS.max_torque_n_m == pytest.approx((F_MAX * ARM, F_MAX * ARM, 2.0 * F_MAX * KAPPA))
    assert X.max_torque_n_m[0] == pytest.approx(math.sqrt(2.0) * F_MAX * ARM)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 0.99), st.floats(0.0, 1.0))
@example(expo=0.10278524561870567, fraction=1.0)  # once gave an actuator of 1 + 2e-16
def test_thrust_curve_linearisation_inverts(expo, fraction):
    curve = ThrustCurve(expo)
    a = curve.actuator(fraction)
    assert 0.0 <= a <= 1.0
    assert curve.thrust_fraction(a) == pytest.approx(fraction, abs=1e-12)
    assert curve.actuator(curve.thrust_fraction(a)) == pytest.approx(a, abs=1e-9)


def test_thrust_curve_values_and_clamping():
    curve = ThrustCurve(0.65)
    assert curve.thrust_fraction(0.5) == pytest.approx(0.35 * 0.5 + 0.65 * 0.25)
    assert curve.actuator(0.3375) == pytest.approx(0.5)
    # the expo curve needs a larger command than the thrust fraction at part throttle
    assert curve.actuator(0.49) > 0.55
    assert curve.thrust_fraction(1.7) == 1.0 and curve.actuator(-0.2) == 0.0
    assert ThrustCurve(0.0).actuator(0.42) == 0.42
    with pytest.raises(ValueError):
        ThrustCurve(1.0)


def test_motor_lag_is_the_exact_first_order_response():
    dt = 1.0 / CONFIG.sim.physics_rate_hz
    curve = ThrustCurve(CONFIG.sim.thrust_expo)
    motors = Motors(VEHICLE, curve, dt, 100.0)
    a = curve.actuator(0.64)  # steady thrust 0.64 F_max -> speed 0.8 w_max
    n = 40
    for _ in range(n):
        motors.step((a, a, a, a))
    tau = VEHICLE.motor_time_constant_s
    w_cmd = 0.8 * VEHICLE.max_rotor_speed_rad_s
    expected = w_cmd + (100.0 - w_cmd) * math.exp(-n * dt / tau)
    assert motors.speeds_rad_s == pytest.approx((expected,) * 4, rel=1e-12)
    for _ in range(2000):
        motors.step((a, a, a, a))
    assert motors.thrusts_n == pytest.approx((0.64 * F_MAX,) * 4, rel=1e-9)
    for _ in range(2000):
        motors.step((2.0, -1.0, 1.0, 0.0))  # out-of-range commands saturate
    w_max = VEHICLE.max_rotor_speed_rad_s
    assert motors.speeds_rad_s == pytest.approx(
        (w_max, VEHICLE.min_rotor_speed_rad_s, w_max, VEHICLE.min_rotor_speed_rad_s), abs=1e-6
    )
