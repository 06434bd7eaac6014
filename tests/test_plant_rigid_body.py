"""RK4 rigid body (docs/method.md#plant): conservation laws, gyroscopic sign, accuracy order."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sitl.config import load_sitl_config
from sitl.plant.rigid_body import RigidBody
from stwind_companion.frames import GRAVITY_M_S2, rotation_from_quaternion

VEHICLE = dataclasses.replace(load_sitl_config().vehicle, inertia_kg_m2=(0.03, 0.05, 0.07))  # asymmetric


def _tumbling_body(rotor_momentum: float, dt: float, duration_s: float) -> tuple[RigidBody, list[np.ndarray]]:
    body = RigidBody(VEHICLE, (0.0, 0.0, -100.0), (1.0, 0.0, 0.0, 0.0))
    body.wx, body.wy, body.wz = 1.0, 2.0, -0.7
    inertia = np.diag(VEHICLE.inertia_kg_m2)
    momenta = []
    for _ in range(round(duration_s / dt)):
        # free fall, no torque: lift-free rotors (thrust 0) that keep spinning (h_z fixed)
        body.step(dt, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), rotor_momentum)
        h = inertia @ np.array(body.body_rates) + np.array([0.0, 0.0, rotor_momentum])
        momenta.append(rotation_from_quaternion(body.quaternion) @ h)
    return body, momenta


@pytest.mark.parametrize("rotor_momentum", [0.0, 0.02])
def test_angular_momentum_is_conserved_in_the_world_frame(rotor_momentum):
    """I w' = -w x (I w + h) conserves R (I w + h): this pins the gyroscopic term's sign."""
    body, momenta = _tumbling_body(rotor_momentum, 1.0 / 400.0, 2.0)
    drift = max(np.linalg.norm(m - momenta[0]) for m in momenta)
    assert drift < 1e-7 * np.linalg.norm(momenta[0])
    assert sum(c * c for c in body.quaternion) == pytest.approx(1.0, abs=1e-15)


def test_rk4_error_shrinks_fourth_order():
    """Halving dt divides the attitude error (against a fine reference) by ~16."""
    reference = _tumbling_body(0.02, 1.0 / 6400.0, 1.0)[0].quaternion
    errors = [
        np.linalg.norm(np.subtract(_tumbling_body(0.02, dt, 1.0)[0].quaternion, reference)) for dt in (1 / 100, 1 / 200)
    ]
    assert 12.0 < errors[0] / errors[1] < 20.0


def test_free_fall_and_constant_force_kinematics():
    body = RigidBody(VEHICLE, (1.0, 2.0, -100.0), (1.0, 0.0, 0.0, 0.0))
    body.vx = 3.0
    m = VEHICLE.mass_kg
    force = (0.5, -0.2, 0.0)
    for _ in range(400):
        body.step(0.0025, 0.0, (0.0, 0.0, 0.0), force)
    assert body.position_ned == pytest.approx(
        (1.0 + 3.0 + 0.5 * force[0] / m, 2.0 + 0.5 * force[1] / m, -100.0 + 0.5 * GRAVITY_M_S2), rel=1e-12
    )
    assert body.acceleration_ned == pytest.approx((force[0] / m, force[1] / m, GRAVITY_M_S2), rel=1e-12)


def test_touchdown_levels_and_stops_the_body():
    body = RigidBody(VEHICLE, (0.0, 0.0, -0.05), (0.9, 0.1, -0.2, 0.3))
    body.vx, body.vz, body.wy = 1.0, 2.0, 0.5
    for _ in range(100):
        body.step(0.0025, 0.0, (0.0, 0.0, 0.0), (3.0, 0.0, 0.0))
    assert body.on_ground and body.pz == 0.0
    assert body.velocity_ned == (0.0, 0.0, 0.0) and body.body_rates == (0.0, 0.0, 0.0)
    qw, qx, qy, qz = body.quaternion
    assert qx == 0.0 and qy == 0.0
    assert body.touchdown_speed_m_s > 2.0
    # a horizontal push and thrust below weight leave it where it is
    body.step(0.0025, 0.9 * VEHICLE.weight_n, (0.1, 0.0, 0.0), (3.0, 0.0, 0.0))
    assert body.position_ned[2] == 0.0 and body.velocity_ned == (0.0, 0.0, 0.0)
    body.step(0.0025, 1.1 * VEHICLE.weight_n, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert not body.on_ground and body.vz < 0.0
