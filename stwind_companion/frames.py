"""Frames, rotations and unit conversions: the one place where they live (docs/method.md#frames-and-units).

Conventions used everywhere in the project:

- world frame NED (x north, y east, z down), body frame FRD (x forward, y right, z down);
- Euler angles ZYX (yaw ``psi``, pitch ``theta``, roll ``phi``), as in MAVLink ATTITUDE;
- quaternions as ``(w, x, y, z)``, rotating body vectors into NED (MAVLink's q1..q4);
- SI units and radians inside; degrees only at the edges (config keys ending ``_deg``,
  MAVLink fields in cdeg / degE7 / cm / mm, handled by the helpers at the bottom).

Scalar functions use :mod:`math` (they run in the 50 Hz loop, where numpy's per-call
overhead would dominate); array-returning ones return small numpy arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

GRAVITY_M_S2 = 9.80665
"""Standard gravity (m/s^2), as ArduPilot's GRAVITY_MSS."""

E3 = np.array([0.0, 0.0, 1.0])


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def rotation_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Body(FRD)->world(NED) rotation matrix R(phi, theta, psi) = Rz(psi) Ry(theta) Rx(phi)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def thrust_axis_ned(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """Third column of R, R e3: the body z axis (down through the belly) in NED.

    Thrust acts along -R e3, so the acceleration from a collective thrust T is
    -(T/m) R e3.
    """
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return (cr * sp * cy + sr * sy, cr * sp * sy - sr * cy, cr * cp)


def euler_from_rotation(rot: np.ndarray) -> tuple[float, float, float]:
    """Inverse of :func:`rotation_from_euler`: (roll, pitch, yaw) in rad, yaw in [-pi, pi]."""
    pitch = -math.asin(max(-1.0, min(1.0, float(rot[2, 0]))))
    roll = math.atan2(float(rot[2, 1]), float(rot[2, 2]))
    yaw = math.atan2(float(rot[1, 0]), float(rot[0, 0]))
    return roll, pitch, yaw


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """ZYX Euler angles -> unit quaternion (w, x, y, z), body->NED (MAVLink q1..q4)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quaternion(q: Sequence[float]) -> tuple[float, float, float]:
    """Unit quaternion (w, x, y, z) -> ZYX Euler (roll, pitch, yaw) in rad."""
    w, x, y, z = (float(c) for c in q)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def rotation_from_quaternion(q: Sequence[float]) -> np.ndarray:
    """Unit quaternion (w, x, y, z) -> body->NED rotation matrix."""
    w, x, y, z = (float(c) for c in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_from_rotation(rot: np.ndarray) -> tuple[float, float, float, float]:
    """Rotation matrix -> unit quaternion (w, x, y, z) with w >= 0 (Shepperd's method)."""
    m = rot
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    w, x, y, z = (float(c) for c in q)
    return (w, x, y, z) if w >= 0.0 else (-w, -x, -y, -z)


def quaternion_multiply(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    """Hamilton product a * b of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quaternion_norm(q: Sequence[float]) -> float:
    return math.sqrt(sum(float(c) * float(c) for c in q))


def tilt_angle(roll: float, pitch: float) -> float:
    """Angle (rad) between the body z axis and the vertical: acos(cos(roll) cos(pitch))."""
    return math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))


# --- MAVLink / log units <-> SI -------------------------------------------------------


def deg_to_rad(deg: float) -> float:
    return math.radians(deg)


def rad_to_deg(rad: float) -> float:
    return math.degrees(rad)


def cdeg_to_rad(cdeg: float) -> float:
    """Centidegrees (ArduPilot ANGLE_MAX, GLOBAL_POSITION_INT.hdg) -> rad."""
    return math.radians(cdeg / 100.0)


def rad_to_cdeg(rad: float) -> float:
    return math.degrees(rad) * 100.0


def dege7_to_deg(value: int) -> float:
    """MAVLink lat/lon in degE7 -> degrees."""
    return value * 1e-7


def deg_to_dege7(deg: float) -> int:
    return int(round(deg * 1e7))


def cm_to_m(value: float) -> float:
    return value * 0.01


def m_to_cm(value: float) -> float:
    return value * 100.0


def mm_to_m(value: float) -> float:
    return value * 0.001


def m_to_mm(value: float) -> float:
    return value * 1000.0


def ms_to_s(value_ms: float) -> float:
    """MAVLink time_boot_ms -> s."""
    return value_ms * 1e-3


def us_to_s(value_us: float) -> float:
    """MAVLink/DataFlash microseconds (time_usec, TimeUS, message intervals) -> s."""
    return value_us * 1e-6


def s_to_us(value_s: float) -> int:
    return int(round(value_s * 1e6))


# Earth radius for the flat-earth NED <-> WGS84 approximation used around the home point.
EARTH_RADIUS_M = 6378137.0


def ned_offset_to_latlon(lat0_deg: float, lon0_deg: float, north_m: float, east_m: float) -> tuple[float, float]:
    """Flat-earth offset from a reference point (good to < 1 cm over a few km)."""
    dlat = math.degrees(north_m / EARTH_RADIUS_M)
    dlon = math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(lat0_deg))))
    return lat0_deg + dlat, lon0_deg + dlon


def latlon_to_ned_offset(lat0_deg: float, lon0_deg: float, lat_deg: float, lon_deg: float) -> tuple[float, float]:
    """Inverse of :func:`ned_offset_to_latlon`: (north_m, east_m)."""
    north = math.radians(lat_deg - lat0_deg) * EARTH_RADIUS_M
    east = math.radians(lon_deg - lon0_deg) * EARTH_RADIUS_M * math.cos(math.radians(lat0_deg))
    return north, east


def wind_from_direction_to_force_direction(from_deg: float) -> tuple[float, float]:
    """Unit NED (north, east) vector a wind blowing FROM ``from_deg`` (true) pushes toward.

    ArduPilot's SIM_WIND_DIR and the WIND message give where the wind comes from; the force
    points the opposite way: a wind from 270 deg (west) pushes east, (0, 1).
    """
    to = math.radians(from_deg + 180.0)
    return math.cos(to), math.sin(to)


# --- quaternion helpers on plain floats (the simulator's 400 Hz inner loop) -------------


def quaternion_conjugate(q: Sequence[float]) -> tuple[float, float, float, float]:
    """Inverse of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return (w, -x, -y, -z)


def rotation_vector_from_quaternion(q: Sequence[float]) -> tuple[float, float, float]:
    """Unit quaternion -> rotation vector (axis * angle, rad), angle in [0, pi].

    The shortest rotation: q and -q give the same vector (ArduPilot's to_axis_angle with
    its wrap_PI).
    """
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s == 0.0:
        return (0.0, 0.0, 0.0)
    k = 2.0 * math.atan2(s, w) / s
    return (k * x, k * y, k * z)


def quaternion_from_rotation_vector(v: Sequence[float]) -> tuple[float, float, float, float]:
    """Rotation vector (axis * angle, rad) -> unit quaternion (w, x, y, z)."""
    vx, vy, vz = v
    angle = math.sqrt(vx * vx + vy * vy + vz * vz)
    if angle == 0.0:
        return (1.0, 0.0, 0.0, 0.0)
    k = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), k * vx, k * vy, k * vz)


def rotate_vector(q: Sequence[float], v: Sequence[float]) -> tuple[float, float, float]:
    """q (x) (0, v) (x) q*: the vector v of q's source frame expressed in its target frame
    (body -> NED for an attitude quaternion)."""
    w, x, y, z = q
    vx, vy, vz = v
    # v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    cx = y * vz - z * vy
    cy = z * vx - x * vz
    cz = x * vy - y * vx
    return (
        vx + 2.0 * (w * cx + y * cz - z * cy),
        vy + 2.0 * (w * cy + z * cx - x * cz),
        vz + 2.0 * (w * cz + x * cy - y * cx),
    )


def bearing_deg(north: float, east: float) -> float:
    """Where a horizontal NED vector points: deg clockwise from north, in [0, 360).

    The inverse of :func:`wind_from_direction_to_force_direction` up to the 180 deg
    FROM/TO flip: a force pushing east has bearing 90.
    """
    return math.degrees(math.atan2(east, north)) % 360.0
