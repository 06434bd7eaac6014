"""The EKF-like state estimate: exact when noise is off; noise statistics, bias walk, delay, rate."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sitl.config import load_sitl_config
from sitl.plant import ConstantForce, ForceWind, SimulatedQuadrotor
from sitl.plant.sensors import NoisyEstimator
from stwind_companion.control.types import VehicleState
from stwind_companion.frames import euler_from_quaternion, quaternion_from_euler

CONFIG = load_sitl_config()
RATE = CONFIG.sim.physics_rate_hz
DT = 1.0 / RATE


def _truth(t: float):
    """A known smooth motion: position, velocity, attitude and rates as functions of t."""
    q = quaternion_from_euler(0.1 * math.sin(t), 0.05 * t, 0.2 + 0.01 * t)
    return ((t, 2.0 * t, -3.0 + 0.1 * t), (1.0, 2.0, 0.1), q, (0.1 * math.cos(t), 0.05, 0.01))


def _feed(estimator: NoisyEstimator, duration_s: float):
    """Run the estimator over a truth history; return (tick times, samples)."""
    samples = []
    for k in range(1, int(round(duration_s * RATE)) + 1):
        t = k * DT
        estimator.record(k, t, _truth(t))
        if k % estimator.steps_per_sample == 0:
            samples.append(estimator.latest)
    return samples


def test_noise_off_estimate_is_the_exact_truth_now():
    quad = SimulatedQuadrotor(CONFIG, ForceWind(ConstantForce((0.3, 0.2, 0.0))), noise=False, seed=1)
    quad.set_attitude_target_euler(0.05, -0.04, 0.1, quad.hover_throttle)
    for _ in range(7):
        quad.advance(0.0125)  # not a multiple of the telemetry period: no hold either
        truth, est = quad.truth, quad.estimate()
        assert est.time_s == truth.time_s
        assert est.position_ned == truth.position_ned and est.velocity_ned == truth.velocity_ned
        assert est.quaternion == truth.quaternion and est.body_rates == truth.body_rates
        assert (est.roll, est.pitch, est.yaw) == (truth.roll, truth.pitch, truth.yaw)
    state = est.to_vehicle_state()
    assert isinstance(state, VehicleState)
    assert state == VehicleState(
        est.time_s, est.position_ned, est.velocity_ned, est.roll, est.pitch, est.yaw, est.body_rates
    )


SILENT = dataclasses.replace(
    CONFIG.sim.noise,
    position_std_m=0.0,
    position_wander_std_m=0.0,
    position_bias_walk_m_per_sqrt_s=0.0,
    velocity_std_m_s=0.0,
    velocity_bias_ned_m_s=(0.0, 0.0, 0.0),
    velocity_heading_error_deg=0.0,
    attitude_std_rad=0.0,
    rate_std_rad_s=0.0,
)


def test_delays_are_whole_physics_steps_per_quantity_and_samples_come_at_the_telemetry_rate():
    silent = dataclasses.replace(SILENT, position_delay_s=0.04, velocity_delay_s=0.01, attitude_delay_s=0.02)
    est = NoisyEstimator(silent, RATE, 50.0, seed=1, initial_truth=_truth(0.0))
    assert est.steps_per_sample == 8
    assert (est.position_delay_steps, est.velocity_delay_steps, est.attitude_delay_steps) == (16, 4, 8)
    samples = _feed(est, 2.0)
    assert len(samples) == 100
    for i, s in enumerate(samples):
        t = 0.02 * (i + 1)
        assert s.time_s == pytest.approx(t)
        assert s.position_ned == pytest.approx(_truth(max(t - 0.04, 0.0))[0], abs=1e-12)
        _, _, q, w = _truth(max(t - 0.02, 0.0))
        assert (s.roll, s.pitch, s.yaw) == pytest.approx(euler_from_quaternion(q), abs=1e-12)
        assert s.body_rates == pytest.approx(w, abs=1e-12)


def test_velocity_bias_and_heading_error_are_deterministic():
    skewed = dataclasses.replace(
        SILENT, velocity_delay_s=0.0, velocity_bias_ned_m_s=(-0.02, 0.01, 0.005), velocity_heading_error_deg=-1.0
    )
    s = _feed(NoisyEstimator(skewed, RATE, 50.0, seed=1, initial_truth=_truth(0.0)), 0.1)[-1]
    c, n = math.cos(math.radians(-1.0)), math.sin(math.radians(-1.0))
    assert s.velocity_ned == pytest.approx((c * 1.0 - n * 2.0 - 0.02, n * 1.0 + c * 2.0 + 0.01, 0.105), abs=1e-12)


def test_velocity_lags_the_slow_acceleration_not_the_fast():
    """EKF3's GPS-fusion lag: under a steady acceleration the velocity reads 40 ms behind
    (v - 0.04 a), yet a sudden change shows at once (91 % of a step in the next sample;
    a plain 40 ms delay would show none of it for two samples)."""
    from sitl.plant.sensors import VELOCITY_ACCEL_LAG_S

    silent = dataclasses.replace(SILENT, velocity_delay_s=0.0)
    still = ((0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    est = NoisyEstimator(silent, RATE, 50.0, seed=1, initial_truth=still)
    k = 0
    for k in range(1, int(5.0 * RATE) + 1):  # 2 m/s^2 north for 5 s
        est.record(k, k * DT, ((0.0, 0.0, -2.0), (2.0 * k * DT, 0.0, 0.0), still[2], still[3]))
    assert est.latest.velocity_ned[0] == pytest.approx(10.0 - VELOCITY_ACCEL_LAG_S * 2.0, abs=2e-3)
    est = NoisyEstimator(silent, RATE, 50.0, seed=1, initial_truth=still)
    for j in range(1, est.steps_per_sample + 1):  # a 1 m/s step east
        est.record(j, j * DT, ((0.0, 0.0, -2.0), (0.0, 1.0, 0.0), still[2], still[3]))
    assert est.latest.velocity_ned[1] == pytest.approx(0.915, abs=0.01)


def test_noise_statistics_wander_and_bias_random_walk():
    noise = CONFIG.sim.noise
    est = NoisyEstimator(noise, RATE, 50.0, seed=11, initial_truth=_truth(0.0))
    biases, wanders = [], []
    errors = {"p": [], "v": [], "att": [], "w": []}
    c, n = (
        math.cos(math.radians(noise.velocity_heading_error_deg)),
        math.sin(math.radians(noise.velocity_heading_error_deg)),
    )
    for k in range(1, int(200.0 * RATE) + 1):  # 200 s: 10 000 samples
        t = k * DT
        est.record(k, t, _truth(t))
        if k % est.steps_per_sample == 0:
            s = est.latest
            p = _truth(t - est.position_delay_steps * DT)[0]
            vx, vy, vz = _truth(t - est.velocity_delay_steps * DT)[1]
            _, _, q, w = _truth(t - est.attitude_delay_steps * DT)
            bias, wander = est.position_bias_m, est.position_wander_m
            biases.append(bias)
            wanders.append(wander)
            errors["p"].append(np.subtract(s.position_ned, p) - bias - wander)
            v_turned = np.array((c * vx - n * vy, n * vx + c * vy, vz)) + noise.velocity_bias_ned_m_s
            errors["v"].append(np.subtract(s.velocity_ned, v_turned))
            errors["att"].append(np.subtract((s.roll, s.pitch, s.yaw), euler_from_quaternion(q)))
            errors["w"].append(np.subtract(s.body_rates, w))
    for key, sigma in (
        ("p", noise.position_std_m),
        ("v", noise.velocity_std_m_s),
        ("att", noise.attitude_std_rad),
        ("w", noise.rate_std_rad_s),
    ):
        e = np.array(errors[key])
        assert np.allclose(e.std(axis=0), sigma, rtol=0.05), key
        assert np.all(np.abs(e.mean(axis=0)) < 4.0 * sigma / math.sqrt(len(e))), key
    steps = np.diff(np.array(biases), axis=0)
    assert np.allclose(steps.std(axis=0), noise.position_bias_walk_m_per_sqrt_s * math.sqrt(0.02), rtol=0.05)
    # Gauss-Markov wander: its std and its one-sample autocorrelation exp(-T / tau)
    x = np.array(wanders)
    assert np.allclose(x.std(axis=0), noise.position_wander_std_m, rtol=0.2)
    lag1 = [np.corrcoef(x[:-1, i], x[1:, i])[0, 1] for i in range(3)]
    assert np.allclose(lag1, math.exp(-0.02 / noise.position_wander_time_s), atol=0.005)
    # the quaternion agrees with the noisy Euler angles
    s = est.latest
    assert euler_from_quaternion(s.quaternion) == pytest.approx((s.roll, s.pitch, s.yaw), abs=1e-12)


def test_noisy_estimate_is_held_between_samples_and_seeded():
    def run(seed):
        quad = SimulatedQuadrotor(CONFIG, None, noise=True, seed=seed)
        quad.advance(0.02)
        first = quad.estimate()
        quad.advance(0.01)  # half a period: the same sample
        assert quad.estimate() is first
        quad.advance(0.01)
        return first, quad.estimate()

    a0, a1 = run(3)
    assert a0.time_s == pytest.approx(0.02) and a1.time_s == pytest.approx(0.04)
    assert a1 != a0
    assert (a0, a1) == run(3)
    assert run(4)[1].position_ned != a1.position_ned


def test_telemetry_faster_than_physics_is_a_config_error():
    from stwind_companion.config import ConfigError

    with pytest.raises(ConfigError, match="sim.telemetry_rate_hz"):
        load_sitl_config(overrides={"sim": {"telemetry_rate_hz": 2.0 * RATE}})
