"""Closed-loop behaviour of the simulated quadrotor (docs/method.md#plant, docs/method.md#tilt-limit), all in sim time."""

from __future__ import annotations

import math

import pytest

from sitl.config import load_sitl_config
from sitl.plant import (
    AirVelocityWind,
    ConstantForce,
    DragModel,
    ForceWind,
    SimulatedQuadrotor,
    make_dryden,
)
from stwind_companion.frames import GRAVITY_M_S2, quaternion_from_euler


@pytest.fixture(scope="module")
def config():
    return load_sitl_config()


def test_hover_holds_still_with_the_hover_throttle(config):
    quad = SimulatedQuadrotor(config, None, noise=False, seed=1)
    assert quad.hover_throttle == pytest.approx(config.vehicle.weight_n / config.vehicle.max_thrust_n)
    quad.advance(10.0)
    truth = quad.truth
    assert quad.time_s == pytest.approx(10.0)
    assert max(abs(p - r) for p, r in zip(truth.position_ned, (0.0, 0.0, -2.0))) < 1e-9
    assert max(abs(v) for v in truth.velocity_ned) < 1e-9
    assert truth.thrust_n == pytest.approx(config.vehicle.weight_n, rel=1e-9)
    assert not truth.on_ground


def test_zero_throttle_falls_at_g(config):
    quad = SimulatedQuadrotor(config, None, noise=False, seed=1, initial_position_ned=(0.0, 0.0, -50.0))
    quad.set_attitude_target((1.0, 0.0, 0.0, 0.0), 0.0)
    quad.advance(0.5)  # rotors spin down with the 30 ms lag: thrust ~ e^(-33) of hover
    ax, ay, az = quad.truth.acceleration_ned
    assert az == pytest.approx(GRAVITY_M_S2, abs=1e-6)
    assert abs(ax) < 1e-9 and abs(ay) < 1e-9
    v0 = quad.truth.velocity_ned[2]
    quad.advance(1.0)
    assert quad.truth.velocity_ned[2] - v0 == pytest.approx(GRAVITY_M_S2, rel=1e-6)


def test_constant_wind_force_on_level_hover_accelerates_at_f_over_m(config):
    force = (0.5, -0.3, 0.0)
    quad = SimulatedQuadrotor(config, ForceWind(ConstantForce(force)), noise=False, seed=1)
    quad.advance(1.0)
    m = config.vehicle.mass_kg
    truth = quad.truth
    # No moment from the wind, so the attitude stays level and x = F t^2 / (2 m) exactly.
    assert truth.position_ned[0] == pytest.approx(0.5 * force[0] / m, rel=1e-9)
    assert truth.position_ned[1] == pytest.approx(0.5 * force[1] / m, rel=1e-9)
    assert truth.position_ned[2] == pytest.approx(-2.0, abs=1e-9)
    assert truth.acceleration_ned[0] == pytest.approx(force[0] / m, rel=1e-9)
    assert quad.wind_force_n == force


@pytest.mark.parametrize(
    ("roll", "pitch", "axis", "sign"),
    [(0.0, -0.15, 0, 1.0), (0.0, 0.15, 0, -1.0), (0.15, 0.0, 1, 1.0), (-0.15, 0.0, 1, -1.0)],
)
def test_tilt_direction_accelerates_as_spec_4_3_says(config, roll, pitch, axis, sign):
    """Pitch negative (nose down) goes north, roll positive (right wing down) goes east."""
    quad = SimulatedQuadrotor(config, None, noise=False, seed=1)
    tilt_cos = math.cos(roll) * math.cos(pitch)
    quad.set_attitude_target_euler(roll, pitch, 0.0, quad.hover_throttle / tilt_cos)
    quad.advance(1.5)  # attitude settled (90 % in ~0.3 s)
    accel = quad.truth.acceleration_ned
    expected = GRAVITY_M_S2 * math.tan(abs(roll) + abs(pitch))  # one of them is zero
    assert sign * accel[axis] == pytest.approx(expected, rel=0.01)
    assert abs(accel[1 - axis]) < 0.01 * expected
    assert abs(accel[2]) < 0.01
    assert sign * quad.truth.velocity_ned[axis] > 1.5


def test_yaw_target_turns_nose_right_for_positive_yaw(config):
    quad = SimulatedQuadrotor(config, None, noise=False, seed=1)
    quad.set_attitude_target_euler(0.0, 0.0, 0.3, quad.hover_throttle)
    quad.advance(0.2)
    assert quad.truth.body_rates[2] > 0.1  # rad/s, turning right (FRD +z)
    quad.advance(2.9)
    assert quad.truth.yaw == pytest.approx(0.3, abs=0.005)
    assert abs(quad.truth.roll) < 1e-3 and abs(quad.truth.pitch) < 1e-3


def test_takeoff_and_touchdown_on_the_ground_plane(config):
    quad = SimulatedQuadrotor(config, None, noise=False, seed=1, initial_yaw=0.5, on_ground=True)
    assert quad.on_ground and quad.truth.position_ned[2] == 0.0 and not quad.armed
    quad.set_attitude_target_euler(0.0, 0.0, 0.5, 0.3)  # below hover throttle: stays put
    quad.set_armed(True)
    quad.advance(2.0)
    assert quad.on_ground and quad.truth.position_ned == (0.0, 0.0, 0.0)
    quad.set_attitude_target_euler(0.0, 0.0, 0.5, 0.6)
    quad.advance(2.0)
    truth = quad.truth
    assert not truth.on_ground and truth.position_ned[2] < -1.0 and truth.velocity_ned[2] < -0.5
    quad.set_attitude_target_euler(0.0, 0.0, 0.5, 0.4)  # descend
    quad.advance(6.0)
    truth = quad.truth
    assert truth.on_ground
    assert truth.position_ned[2] == 0.0
    assert truth.velocity_ned == (0.0, 0.0, 0.0) and truth.body_rates == (0.0, 0.0, 0.0)
    assert truth.roll == pytest.approx(0.0, abs=1e-12) and truth.pitch == pytest.approx(0.0, abs=1e-12)
    assert truth.yaw == pytest.approx(0.5, abs=1e-3)
    assert quad.touchdown_speed_m_s > 1.0
    z_before = truth.position_ned[2]
    quad.advance(1.0)  # thrust below weight: it sits there
    assert quad.on_ground and quad.truth.position_ned[2] == z_before


def test_disarmed_vehicle_spins_down_and_falls(config):
    quad = SimulatedQuadrotor(config, None, noise=False, seed=1, initial_position_ned=(0.0, 0.0, -10.0))
    hover_speed = quad.truth.rotor_speeds[0]
    quad.set_armed(False)
    quad.advance(0.5)
    decay = math.exp(-0.5 / config.vehicle.motor_time_constant_s)  # the exact first-order lag
    assert quad.truth.rotor_speeds == pytest.approx((hover_speed * decay,) * 4, rel=1e-9)
    assert quad.motor_commands == (0.0, 0.0, 0.0, 0.0)
    assert quad.truth.acceleration_ned[2] == pytest.approx(GRAVITY_M_S2, abs=1e-4)


def _noisy_turbulent_run(config, seed: int):
    wind = AirVelocityWind((1.0, 3.0, 0.0), DragModel.from_config(config.sim.drag), make_dryden(config, 8.0, seed))
    quad = SimulatedQuadrotor(config, wind, noise=True, seed=seed)
    quad.set_attitude_target(quaternion_from_euler(0.05, -0.05, 0.1), quad.hover_throttle * 1.01)
    quad.advance(3.0)
    return quad


def test_same_seed_gives_the_same_trajectory_bit_for_bit(config):
    a, b = _noisy_turbulent_run(config, 7), _noisy_turbulent_run(config, 7)
    assert a.truth == b.truth
    assert a.estimate() == b.estimate()
    assert a.wind_force_n == b.wind_force_n
    c = _noisy_turbulent_run(config, 8)
    assert c.truth.position_ned != a.truth.position_ned
    assert c.estimate().position_ned != a.estimate().position_ned


def test_invalid_commands_raise_clear_errors(config):
    quad = SimulatedQuadrotor(config, None, noise=False, seed=1)
    with pytest.raises(ValueError, match="finite"):
        quad.set_attitude_target((1.0, 0.0, float("nan"), 0.0), 0.5)
    with pytest.raises(ValueError, match="zero norm"):
        quad.set_attitude_target((0.0, 0.0, 0.0, 0.0), 0.5)
    with pytest.raises(ValueError, match="finite"):
        quad.set_attitude_target((1.0, 0.0, 0.0, 0.0), float("inf"))
    with pytest.raises(ValueError, match="z < 0"):
        SimulatedQuadrotor(config, None, noise=False, seed=1, initial_position_ned=(0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="advance"):
        quad.advance(-1.0)
    quad.set_attitude_target((2.0, 0.0, 0.0, 0.0), 7.0)  # normalised, clamped: flies full throttle
    quad.advance(0.5)
    assert quad.truth.thrust_n == pytest.approx(config.vehicle.max_thrust_n, rel=1e-3)
