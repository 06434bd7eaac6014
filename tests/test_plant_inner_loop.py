"""The simulated autopilot's attitude loops: step responses in sim time."""

from __future__ import annotations

import math

import pytest

from sitl.config import load_sitl_config
from sitl.plant import SimulatedQuadrotor
from sitl.plant.attitude_laws import sqrt_controller

ARDU = load_sitl_config()
ARDU_X = load_sitl_config(overrides={"vehicle": {"frame": "x", "rotor_inertia_kg_m2": 6e-5}})
PAPER = load_sitl_config(overrides={"sim": {"inner_loop": "paper-sta"}})
STEP_RAD = math.radians(10.0)


def _step_response(config, axis: str, duration_s: float):
    """Hovering at 20 m, a 10 deg step on one axis; returns (t90, peak/step, final/step)."""
    quad = SimulatedQuadrotor(config, None, noise=False, seed=1, initial_position_ned=(0.0, 0.0, -20.0))
    angles = {"roll": 0.0, "pitch": 0.0, "yaw": 0.0, axis: STEP_RAD}
    tilt_cos = math.cos(angles["roll"]) * math.cos(angles["pitch"])
    quad.set_attitude_target_euler(angles["roll"], angles["pitch"], angles["yaw"], quad.hover_throttle / tilt_cos)
    t90, peak = None, 0.0
    for _ in range(round(duration_s / quad.dt)):
        quad.step()
        value = getattr(quad.truth, axis)
        if t90 is None and value >= 0.9 * STEP_RAD:
            t90 = quad.time_s
        peak = max(peak, value)
    return t90, peak / STEP_RAD, getattr(quad.truth, axis) / STEP_RAD


@pytest.mark.parametrize(
    ("config", "axis"),
    [(ARDU, "pitch"), (ARDU, "roll"), (ARDU_X, "pitch")],
    ids=["plus-pitch", "plus-roll", "x-gyro-pitch"],
)
def test_ardupilot_loop_reaches_90_percent_of_a_10_deg_step_like_real_arducopter(config, axis):
    """Real ArduCopter: 90 % of a 10 deg pitch step in about 0.37 s (docs/method.md#plant)."""
    t90, peak, final = _step_response(config, axis, 1.5)
    assert t90 == pytest.approx(0.37, abs=0.1)
    assert peak < 1.05  # no more than 5 % overshoot
    assert final == pytest.approx(1.0, abs=0.01)


def test_ardupilot_loop_yaw_step_settles():
    t90, peak, final = _step_response(ARDU, "yaw", 3.0)
    assert t90 < 0.8 and peak < 1.1 and final == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("axis", ["pitch", "roll", "yaw"])
def test_paper_sta_inner_loop_tracks_steps(axis):
    """The paper's STA attitude laws (eqs. 30, 37, Table II) converge without overshoot."""
    t90, peak, final = _step_response(PAPER, axis, 4.0)
    assert t90 < (1.0 if axis != "yaw" else 1.5)
    assert peak < 1.02 and final == pytest.approx(1.0, abs=0.01)


def test_paper_sta_inner_loop_hovers_still():
    quad = SimulatedQuadrotor(PAPER, None, noise=False, seed=1)
    quad.advance(5.0)
    assert max(abs(p - r) for p, r in zip(quad.truth.position_ned, (0.0, 0.0, -2.0))) < 1e-9


def test_body_rate_feed_forward_turns_the_target():
    """With body rates given the target is integrated forward (ArduCopter input_quaternion)."""
    quad = SimulatedQuadrotor(ARDU, None, noise=False, seed=1)
    quad.set_attitude_target((1.0, 0.0, 0.0, 0.0), quad.hover_throttle, body_rates=(0.0, 0.0, 0.2))
    quad.advance(3.0)
    # 0.2 rad/s for 3 s = 0.6 rad, less the shaping lag (~ tc * rate)
    assert quad.truth.yaw == pytest.approx(0.6, abs=0.06)
    assert quad.truth.body_rates[2] == pytest.approx(0.2, abs=0.01)


def test_sqrt_controller_matches_arducopter():
    p, lim, dt = 4.5, 9.6, 0.0025
    linear = lim / p**2
    assert sqrt_controller(0.5 * linear, p, lim, dt) == pytest.approx(p * 0.5 * linear)
    assert sqrt_controller(2.0 * linear, p, lim, dt) == pytest.approx(
        math.sqrt(2 * lim * (2.0 * linear - 0.5 * linear))
    )
    assert sqrt_controller(-2.0 * linear, p, lim, dt) == pytest.approx(-math.sqrt(2 * lim * 1.5 * linear))
    # continuous at the switch point, and never more than the error per step
    assert sqrt_controller(linear * (1 + 1e-9), p, lim, dt) == pytest.approx(p * linear, rel=1e-6)
    assert sqrt_controller(1e-4, 1000.0, 0.0, dt) == pytest.approx(1e-4 / dt)
    assert sqrt_controller(0.2, 0.0, lim, 0.1) == pytest.approx(math.sqrt(2 * lim * 0.2))


def test_quaternion_helpers_used_by_the_loop():
    import numpy as np

    from stwind_companion import frames

    q = frames.quaternion_from_euler(0.3, -0.2, 2.9)
    v = (0.4, -1.2, 2.0)
    assert frames.rotate_vector(q, v) == pytest.approx(tuple(frames.rotation_from_quaternion(q) @ v), abs=1e-12)
    r = frames.rotation_vector_from_quaternion(q)
    assert frames.quaternion_from_rotation_vector(r) == pytest.approx(q, abs=1e-12)
    # q and -q are one rotation: the shortest rotation vector either way
    assert frames.rotation_vector_from_quaternion(tuple(-c for c in q)) == pytest.approx(r, abs=1e-12)
    assert np.linalg.norm(r) <= math.pi
    assert frames.quaternion_multiply(frames.quaternion_conjugate(q), q) == pytest.approx(
        (1.0, 0.0, 0.0, 0.0), abs=1e-12
    )
    assert frames.rotation_vector_from_quaternion((1.0, 0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)
