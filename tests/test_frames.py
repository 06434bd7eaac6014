"""Frame, Euler, quaternion and unit helpers round-trip (docs/method.md#frames-and-units)."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from stwind_companion import frames

angles = st.tuples(
    st.floats(-math.pi + 1e-6, math.pi - 1e-6),
    st.floats(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3),
    st.floats(-math.pi + 1e-6, math.pi - 1e-6),
)


@given(angles)
def test_euler_quaternion_round_trip(rpy):
    q = frames.quaternion_from_euler(*rpy)
    assert abs(frames.quaternion_norm(q) - 1.0) < 1e-12
    back = frames.euler_from_quaternion(q)
    for a, b in zip(rpy, back):
        assert abs(frames.wrap_pi(a - b)) < 1e-6


@given(angles)
def test_rotation_matrix_consistent_with_quaternion(rpy):
    r1 = frames.rotation_from_euler(*rpy)
    r2 = frames.rotation_from_quaternion(frames.quaternion_from_euler(*rpy))
    np.testing.assert_allclose(r1, r2, atol=1e-12)
    np.testing.assert_allclose(r1 @ r1.T, np.eye(3), atol=1e-12)
    back = frames.euler_from_rotation(r1)
    for a, b in zip(rpy, back):
        assert abs(frames.wrap_pi(a - b)) < 1e-6
    q = frames.quaternion_from_rotation(r1)
    np.testing.assert_allclose(frames.rotation_from_quaternion(q), r1, atol=1e-9)
    np.testing.assert_allclose(frames.thrust_axis_ned(*rpy), r1[:, 2], atol=1e-12)


def test_quaternion_multiply_composes_rotations():
    qa = frames.quaternion_from_euler(0.1, 0.0, 0.0)
    qb = frames.quaternion_from_euler(0.0, 0.2, 0.0)
    r = frames.rotation_from_quaternion(frames.quaternion_multiply(qa, qb))
    np.testing.assert_allclose(r, frames.rotation_from_quaternion(qa) @ frames.rotation_from_quaternion(qb), atol=1e-12)


def test_frd_ned_sign_conventions():
    # Nose down (negative pitch): the thrust (along -R e3) points north.
    axis = frames.thrust_axis_ned(0.0, math.radians(-10), 0.0)
    assert -axis[0] > 0.17 and abs(axis[1]) < 1e-12
    # Right wing down (positive roll): thrust points east.
    axis = frames.thrust_axis_ned(math.radians(10), 0.0, 0.0)
    assert -axis[1] > 0.17
    # Yaw 90 deg: body x points east.
    r = frames.rotation_from_euler(0.0, 0.0, math.pi / 2)
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    assert abs(frames.tilt_angle(math.radians(30), 0.0) - math.radians(30)) < 1e-12


def test_unit_conversions_round_trip():
    assert frames.cdeg_to_rad(4500) == math.pi / 4
    assert abs(frames.rad_to_cdeg(math.pi / 6) - 3000) < 1e-9
    assert frames.deg_to_dege7(frames.dege7_to_deg(-353632610)) == -353632610
    assert frames.m_to_cm(frames.cm_to_m(123.0)) == 123.0
    assert frames.mm_to_m(1500) == 1.5 and frames.m_to_mm(1.5) == 1500
    assert frames.ms_to_s(1500) == 1.5 and frames.us_to_s(2_000_000) == 2.0
    assert frames.s_to_us(0.02) == 20000
    lat, lon = frames.ned_offset_to_latlon(-35.0, 149.0, 100.0, -50.0)
    n, e = frames.latlon_to_ned_offset(-35.0, 149.0, lat, lon)
    assert abs(n - 100.0) < 1e-6 and abs(e + 50.0) < 1e-6


def test_wind_from_direction():
    north, east = frames.wind_from_direction_to_force_direction(270.0)  # from the west
    assert abs(north) < 1e-12 and abs(east - 1.0) < 1e-12
    north, east = frames.wind_from_direction_to_force_direction(0.0)  # from the north
    assert abs(north + 1.0) < 1e-12
