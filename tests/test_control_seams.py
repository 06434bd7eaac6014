"""The controller core at the seams: bumpless engagement, command shaping, the joined
reference and the latency prediction (docs/method.md#engagement, #latency)."""

from __future__ import annotations

import math

import pytest

from stwind_companion.config import load_config
from stwind_companion.control import Reference, VehicleState, make_controller, thrust_acceleration_xy
from stwind_companion.frames import GRAVITY_M_S2
from stwind_companion.trajectory import Circle, Join

CONTROLLERS = ("sta-observer", "sta", "adaptive-sta", "pid", "pid-observer")


def leaning_state(roll=0.12, pitch=-0.2, yaw=0.4) -> VehicleState:
    return VehicleState(10.0, (1.0, -2.0, -2.0), (0.3, -0.1, -0.4), roll, pitch, yaw)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_first_command_after_engage_is_what_the_vehicle_flies(name):
    """Engaged on a vehicle leaning in the wind at 14 N of thrust, with the reference on
    the vehicle's state, the first command is its attitude and thrust (to 1e-9)."""
    cfg = load_config()
    ctl = make_controller(name, cfg)
    state = leaning_state()
    ref = Reference(state.position_ned, state.velocity_ned, (0.0, 0.0, 0.0), state.yaw)
    ctl.engage(state, ref, 14.0)
    cmd = ctl.update(state, ref, 0.02)
    assert cmd.thrust_n == pytest.approx(14.0, abs=1e-9)
    assert (cmd.roll, cmd.pitch, cmd.yaw) == pytest.approx((state.roll, state.pitch, state.yaw), abs=1e-9)
    if ctl.observer is not None:  # the wind that balances the tilt: F = -m a_thr
        a_thr = thrust_acceleration_xy(14.0, cfg.vehicle.mass_kg, state.roll, state.pitch, state.yaw)
        assert ctl.wind_force_estimate_n == pytest.approx(
            (-cfg.vehicle.mass_kg * a_thr[0], -cfg.vehicle.mass_kg * a_thr[1]), rel=1e-6
        )


def test_engage_takes_a_known_wind_estimate():
    cfg = load_config()
    ctl = make_controller("sta-observer", cfg)
    state = leaning_state()
    ctl.engage(state, Reference(state.position_ned, state.velocity_ned, yaw=state.yaw), 14.0, (0.5, 1.5))
    assert ctl.wind_force_estimate_n == pytest.approx((0.5 * cfg.vehicle.mass_kg, 1.5 * cfg.vehicle.mass_kg))


def test_shaping_bounds_every_step_of_tilt_and_thrust():
    """A reference 3 m away with 2 m/s of velocity error: the unshaped law asks for the
    40 deg limit at once; shaped, no cycle turns the thrust axis by more than
    tilt_rate_max * dt or changes the thrust by more than the range / thrust_range_time_s * dt."""
    cfg = load_config()
    ctl = make_controller("sta-observer", cfg)
    state = VehicleState(0.0, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    ctl.engage(state, Reference(state.position_ned), cfg.vehicle.weight_n)
    far = Reference((3.0, 0.0, -4.0), (2.0, 0.0, -1.0))
    dt = 0.02
    prev_axis, prev_thrust = (0.0, 0.0, 1.0), cfg.vehicle.weight_n
    rate = cfg.limits.thrust_rate_max_n_s
    tilts = []
    for k in range(50):
        cmd = ctl.update(VehicleState(k * dt, state.position_ned, state.velocity_ned, 0.0, 0.0, 0.0), far, dt)
        axis = (math.cos(cmd.roll) * math.sin(cmd.pitch), -math.sin(cmd.roll), math.cos(cmd.roll) * math.cos(cmd.pitch))
        turn = math.acos(min(1.0, sum(a * b for a, b in zip(axis, prev_axis))))
        assert turn <= cfg.limits.tilt_rate_max_rad_s * dt + 1e-9
        assert abs(cmd.thrust_n - prev_thrust) <= rate * dt + 1e-9
        prev_axis, prev_thrust = axis, cmd.thrust_n
        tilts.append(cmd.tilt)
    assert max(tilts) == pytest.approx(cfg.limits.angle_max_rad, abs=1e-6)  # reached, in steps
    assert tilts[0] < math.radians(4.0)


def test_join_starts_at_the_vehicle_and_reaches_the_mission_within_limits():
    circle = Circle(3.0, 20.0, 40.0, origin_ned=(0.0, 0.0, -2.0))
    start = Reference((0.1, -0.05, -1.9), (0.0, 0.0, -0.4), (0.0, 0.0, 0.0))
    join = Join(circle, start, 0.0, accel_max_m_s2=0.8, jerk_max_m_s3=5.0)
    r0 = join.reference(0.0)
    assert r0.position_ned == pytest.approx(start.position_ned, abs=1e-12)
    assert r0.velocity_ned == pytest.approx(start.velocity_ned, abs=1e-12)
    assert r0.acceleration_ned == pytest.approx(start.acceleration_ned, abs=1e-12)
    dt, prev = 0.001, None
    for k in range(int(15.0 / dt)):
        t = k * dt
        r, m = join.reference(t), circle.reference(t)
        extra = [a - b for a, b in zip(r.acceleration_ned, m.acceleration_ned)]
        assert math.hypot(*extra) <= 0.8 + 1e-9
        if prev is not None:
            jerk = [(a - b) / dt for a, b in zip(extra, prev)]
            assert math.hypot(*jerk) <= 5.0 * 1.01
        prev = extra
    late = join.reference(15.0)
    assert math.dist(late.position_ned, circle.reference(15.0).position_ned) < 1e-3
    assert join.reference(30.0) == circle.reference(30.0)


def test_latency_prediction_carries_the_state_through_the_commands_in_flight():
    """With 0.1 s of latency and level commands at hover thrust, the prediction is
    p + v tau (no acceleration); after commands asking for 1 m/s^2 north, the velocity
    gains less than 0.1 m/s (the tilt follows with the attitude time constant)."""
    cfg = load_config()
    ctl = make_controller("sta", cfg)
    ctl.latency_s = 0.1
    m = cfg.vehicle.mass_kg
    state = VehicleState(0.0, (0.0, 0.0, -2.0), (1.0, 0.0, 0.0), 0.0, 0.0, 0.0)
    ctl.engage(state, Reference(state.position_ned, state.velocity_ned), m * GRAVITY_M_S2)
    p, v = ctl.predict(0.0, state.position_ned, state.velocity_ned, (0.0, 0.0, 0.0))
    assert p == pytest.approx((0.1, 0.0, -2.0)) and v == pytest.approx((1.0, 0.0, 0.0))
    pitch = -math.atan(1.0 / GRAVITY_M_S2)
    thrust = m * GRAVITY_M_S2 / math.cos(pitch)
    for k in range(5):  # five commands at 50 Hz asking for 1 m/s^2 north
        ctl._remember(k * 0.02, 0.0, pitch, 0.0, thrust)
    _, v = ctl.predict(0.1, (0.0, 0.0, -2.0), (1.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert 1.0 < v[0] < 1.0 + 0.1 * 1.0
    assert v[2] == pytest.approx(0.0, abs=1e-9)
