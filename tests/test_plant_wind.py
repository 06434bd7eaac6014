"""Wind force profiles, drag, Dryden turbulence and the WindModel interface (docs/method.md#plant)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.config import load_sitl_config
from sitl.plant.force_profiles import (
    AdjustableForce,
    ConstantForce,
    OneMinusCosineGust,
    RampForce,
    SinusoidForce,
    StepForce,
    SumForce,
    fixed_for_the_flight,
)
from sitl.plant.wind import D_NEXT, AirVelocityWind, DragModel, DrydenTurbulence, ForceWind, make_dryden

CONFIG = load_sitl_config()
F = (1.0, -4.0, 0.5)


def test_step_and_ramp_values_at_known_times():
    step = StepForce(F, 3.0)
    assert step.force_n(2.999) == (0.0, 0.0, 0.0) and step.force_n(3.0) == F and step.force_n(50.0) == F
    ramp = RampForce(F, 5.0, 2.0)
    assert ramp.force_n(4.0) == (0.0, 0.0, 0.0)
    assert ramp.force_n(5.5) == pytest.approx((0.25, -1.0, 0.125))
    assert ramp.force_n(6.0) == pytest.approx((0.5, -2.0, 0.25))
    assert ramp.force_n(7.0) == F and ramp.force_n(100.0) == F
    assert RampForce(F, 1.0, 0.0).force_n(1.0) == F  # zero-length ramp: a step
    with pytest.raises(ValueError):
        RampForce(F, 0.0, -1.0)


def test_one_minus_cosine_gust_is_the_full_pulse():
    gust = OneMinusCosineGust((0.0, 5.0, 0.0), 2.0, 4.0)
    assert gust.force_n(1.9) == (0.0, 0.0, 0.0)
    assert gust.force_n(3.0) == pytest.approx((0.0, 2.5, 0.0))  # quarter period: half the peak
    assert gust.force_n(4.0) == pytest.approx((0.0, 5.0, 0.0))  # peak at the middle
    assert gust.force_n(5.0) == pytest.approx((0.0, 2.5, 0.0))
    assert gust.force_n(6.0) == (0.0, 0.0, 0.0) and gust.force_n(9.0) == (0.0, 0.0, 0.0)


def test_sinusoid_and_sum():
    sine = SinusoidForce((0.0, 2.0, 0.0), 0.5, offset_ned=(1.0, 0.0, 0.0))
    assert sine.force_n(0.5) == pytest.approx((1.0, 2.0, 0.0))  # sin(pi/2)
    assert sine.force_n(1.5) == pytest.approx((1.0, -2.0, 0.0))
    total = SumForce(ConstantForce((0.1, 0.2, 0.3)), StepForce((1.0, 0.0, 0.0), 1.0), sine)
    assert total.force_n(0.5) == pytest.approx((1.1, 2.2, 0.3))
    assert total.force_n(1.5) == pytest.approx((2.1, -1.8, 0.3))


FIXED_PROFILES = [
    ConstantForce(F),
    StepForce(F, 3.0),
    RampForce(F, 5.0, 2.0),
    RampForce(F, 5.0, 0.0),
    OneMinusCosineGust(F, 4.0, 1.5),
    SinusoidForce(F, 0.7, 0.3, (0.1, 0.2, -0.3)),
    SumForce(RampForce(F, 1.0, 3.0), OneMinusCosineGust((-2.0, 0.5, 0.0), 4.0, 1.5), StepForce(F, 6.0)),
]


@pytest.mark.parametrize("profile", FIXED_PROFILES, ids=lambda p: type(p).__name__)
def test_forces_ahead_equal_the_profile_bit_for_bit(profile):
    """The plant takes a fixed profile's forces a second ahead (forces_n): they must be
    the very floats force_n gives at each physics step, edges included."""
    dt = 1.0 / 400.0
    times = (np.arange(4000) * dt).tolist() + [3.0, 5.0, 7.0, 4.0, 5.5, 6.0]
    ahead = profile.forces_n(np.array(times))
    assert ahead.shape == (len(times), 3)
    assert [tuple(row) for row in ahead.tolist()] == [profile.force_n(t) for t in times]
    assert fixed_for_the_flight(profile)


def test_a_profile_set_live_is_never_taken_ahead():
    assert not fixed_for_the_flight(AdjustableForce(F))
    assert not fixed_for_the_flight(SumForce(ConstantForce(F), AdjustableForce(F)))


def test_adjustable_force_ramps_from_the_force_acting_then():
    live = AdjustableForce((0.0, 1.0, 0.0))
    assert live.force_n(10.0) == (0.0, 1.0, 0.0)
    live.set((0.0, 3.0, 0.0), t=10.0, ramp_s=2.0)
    assert live.force_n(9.0) == pytest.approx((0.0, 1.0, 0.0))
    assert live.force_n(11.0) == pytest.approx((0.0, 2.0, 0.0))
    assert live.force_n(12.5) == (0.0, 3.0, 0.0)
    live.set((0.0, -1.0, 0.0), t=13.0)
    assert live.force_n(13.0) == (0.0, -1.0, 0.0)


def test_drag_force_and_its_inverse():
    drag = DragModel.from_config(CONFIG.sim.drag)
    c1, c2 = CONFIG.sim.drag.linear_n_per_m_s, CONFIG.sim.drag.quadratic_n_per_m2_s2
    force = drag.force_n((3.0, -4.0, 0.0))  # |v_air| = 5 m/s
    assert force == pytest.approx((-(c1 + 5 * c2) * 3.0, (c1 + 5 * c2) * 4.0, 0.0))
    for f in (0.2, 5.0):
        speed = drag.wind_speed_for_force(f)
        assert c1 * speed + c2 * speed**2 == pytest.approx(f)
    assert DragModel(0.5, 0.0).wind_speed_for_force(2.0) == pytest.approx(4.0)


def test_force_wind_reports_force_and_equivalent_wind():
    drag = DragModel.from_config(CONFIG.sim.drag)
    wind = ForceWind(RampForce((0.0, 5.0, 0.0), 0.0, 2.0), drag)
    f = wind.update(1.0, 0.0025, (0.0, 0.0, -2.0), (0.1, 0.0, 0.0))
    assert f == pytest.approx((0.0, 2.5, 0.0)) and wind.force_n == f
    speed = drag.wind_speed_for_force(2.5)
    assert wind.wind_velocity_ned == pytest.approx((0.0, speed, 0.0))
    assert wind.air_velocity_ned == pytest.approx((0.1, -speed, 0.0))


def test_air_velocity_wind_pushes_downwind_and_follows_live_changes():
    drag = DragModel.from_config(CONFIG.sim.drag)
    wind = AirVelocityWind((0.0, 0.0, 0.0), drag, None, mean_time_constant_s=1.0)
    wind.set_mean_wind(8.0, 270.0)  # from the west: blows east
    dt = 0.0025
    wind.update(0.0, dt, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0))
    assert wind.wind_velocity_ned[1] == pytest.approx(8.0 * (1.0 - math.exp(-dt)), rel=1e-9)
    for i in range(1, 4000):  # 10 s = 10 time constants
        f = wind.update(i * dt, dt, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0))
    assert wind.wind_velocity_ned == pytest.approx((0.0, 8.0, 0.0), abs=1e-3)
    expected = CONFIG.sim.drag.linear_n_per_m_s * 8.0 + CONFIG.sim.drag.quadratic_n_per_m2_s2 * 64.0
    assert f[1] == pytest.approx(expected, rel=1e-3) and abs(f[0]) < 1e-9
    # a vehicle drifting with the air feels nothing
    steady = AirVelocityWind((0.0, 8.0, 0.0), drag, None)
    assert steady.update(0.0, dt, (0.0, 0.0, -2.0), (0.0, 8.0, 0.0)) == (0.0, 0.0, 0.0)
    assert steady.air_velocity_ned == (0.0, 0.0, 0.0)


def _sampled_std(turbulence: DrydenTurbulence, dt: float, altitude_m: float, airspeed: float, duration_s: float):
    n = int(duration_s / dt)
    out = np.empty((n, 3))
    for i in range(n):
        out[i] = turbulence.update(dt, altitude_m, airspeed)
    return out.std(axis=0)


def test_dryden_scales_follow_mil_f_8785c():
    d = DrydenTurbulence(10.0, np.random.default_rng(0), 1.0, 3.048)
    h_ft = 10.0 / 0.3048
    l_u, l_w, sigma_u, sigma_w = d.scales(10.0)
    assert l_w == pytest.approx(10.0)
    assert l_u == pytest.approx(h_ft / (0.177 + 0.000823 * h_ft) ** 1.2 * 0.3048)
    assert sigma_w == pytest.approx(1.0)
    assert sigma_u == pytest.approx(1.0 / (0.177 + 0.000823 * h_ft) ** 0.4)
    assert d.scales(0.5) == d.scales(3.048)  # below 10 ft: the 10 ft scales


def test_dryden_sampled_std_is_sigma():
    """Driven by N(0, pi/dt), the sampled output has std sigma (not sigma/sqrt(pi))."""
    d = DrydenTurbulence(10.0, np.random.default_rng(3), 1.0, 3.048)
    _, _, sigma_u, sigma_w = d.scales(10.0)
    # V = 15 m/s: correlation times 4.5 s (u) and 0.7 s (w), so 3000 s gives ~3 % accuracy
    std = _sampled_std(d, 0.01, 10.0, 15.0, 3000.0)
    assert std[0] == pytest.approx(sigma_u, rel=0.10)
    assert std[1] == pytest.approx(sigma_u, rel=0.10)
    assert std[2] == pytest.approx(sigma_w, rel=0.10)
    # at the physics step (400 Hz) the driving noise scales with 1/sqrt(dt) too, and an
    # intensity set in flight takes effect: W20 5 m/s halves sigma
    d = DrydenTurbulence(10.0, np.random.default_rng(4), 1.0, 3.048)
    _sampled_std(d, 1.0 / CONFIG.sim.physics_rate_hz, 10.0, 20.0, 1.0)
    d.w20_m_s = 5.0
    std = _sampled_std(d, 1.0 / CONFIG.sim.physics_rate_hz, 10.0, 20.0, 300.0)
    assert std[2] == pytest.approx(0.5 * sigma_w, rel=0.10)


def test_turbulence_is_reproducible_from_its_seed():
    def run(seed):
        wind = AirVelocityWind((0.0, 3.0, 0.0), DragModel.from_config(CONFIG.sim.drag), make_dryden(CONFIG, 3.0, seed))
        return [wind.update(i * 0.0025, 0.0025, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0)) for i in range(500)]

    a, b, c = run(5), run(5), run(6)
    assert a == b and a != c
    assert len({f for f in a}) > 400  # it does vary


class _PerStepWind:
    """An air-velocity wind behind the plain WindModel interface: the plant steps it in
    Python, one physics step per kernel call (the path every other wind takes)."""

    def __init__(self, wind: AirVelocityWind):
        self.inner = wind

    force_n = property(lambda self: self.inner.force_n)
    wind_velocity_ned = property(lambda self: self.inner.wind_velocity_ned)
    air_velocity_ned = property(lambda self: self.inner.air_velocity_ned)

    def update(self, t, dt, position_ned, velocity_ned):
        return self.inner.update(t, dt, position_ned, velocity_ned)


def _fly_with_live_changes(per_step: bool, noise: bool):
    """12 s (past one block of Dryden's normals) with the mean wind and W20 changed in flight;
    per 0.05 s: position, velocity, the wind's public attributes, the gust."""
    from sitl.plant import SimulatedQuadrotor
    from stwind_companion.frames import quaternion_from_euler

    wind = AirVelocityWind((1.0, 3.0, 0.0), DragModel.from_config(CONFIG.sim.drag), make_dryden(CONFIG, 4.0, 11), 0.5)
    quad = SimulatedQuadrotor(CONFIG, _PerStepWind(wind) if per_step else wind, noise=noise, seed=2)
    rows = []
    for k in range(240):
        if k == 40:
            wind.set_mean_wind(6.0, 200.0, 10.0)
        if k == 80:
            wind.turbulence.w20_m_s = 8.0
        if k == 120:
            wind.turbulence.w20_m_s = 0.0
        if k == 140:
            wind.turbulence.w20_m_s = 2.0
            wind.set_mean_wind(0.0, 0.0)
        quad.set_attitude_target(quaternion_from_euler(0.03 * (k // 20 % 3 - 1), -0.02, 0.1), quad.hover_throttle)
        quad.advance(0.05)
        t = quad.truth
        rows.append(
            (
                *t.position_ned,
                *t.velocity_ned,
                *quad.estimate().position_ned,
                *quad.wind_force_n,
                *wind.wind_velocity_ned,
                *wind.air_velocity_ned,
                *wind.mean_wind_ned,
                *wind.turbulence.velocity_uvw,
            )
        )
    return np.array(rows)


@pytest.mark.parametrize("noise", [False, True])
def test_an_air_wind_stepped_in_the_kernel_is_the_one_stepped_in_python(noise):
    """advance() runs an AirVelocityWind inside the plant's kernel for all its steps, its
    normals drawn ahead: the same flight, bit for bit, as stepping it per physics step
    through WindModel.update, live changes of the mean wind and W20 included."""
    in_kernel = _fly_with_live_changes(False, noise)
    assert np.array_equal(in_kernel, _fly_with_live_changes(True, noise))
    gust = in_kernel[:, 21:24]
    assert np.ptp(gust, axis=0).min() > 0.01 and np.ptp(in_kernel[:, 18:21], axis=0).max() > 3.0  # it gusts, blows
    assert np.all(gust[120:140] == 0.0) and np.all(gust[140:] != 0.0)  # W20 0: no gust, then gusts again


def test_dryden_normals_are_its_generators_blocks_in_order():
    """Drawn ahead or when needed, the normals are the Generator's 4096 x 3 blocks in order."""
    d = DrydenTurbulence(3.0, np.random.default_rng(9), 1.0, 3.048)
    d.update(0.0025, 5.0, 2.0)
    d.reserve(5000)  # the rest of the first block and a second one
    rng = np.random.default_rng(9)
    blocks = np.concatenate([rng.standard_normal((4096, 3)).ravel() for _ in range(2)])
    assert np.array_equal(np.asarray(d.noise), blocks[3:])
    for _ in range(5000):
        d.update(0.0025, 5.0, 2.0)
    row = int(d.state[D_NEXT])
    assert row == 5000 and np.array_equal(np.asarray(d.noise)[3 * row : 3 * row + 3], blocks[3 * 5001 : 3 * 5002])
    for _ in range(3192):  # into the third block, drawn when a step needs it
        d.update(0.0025, 5.0, 2.0)
    assert int(d.state[D_NEXT]) == 1 and np.array_equal(np.asarray(d.noise), rng.standard_normal((4096, 3)).ravel())
