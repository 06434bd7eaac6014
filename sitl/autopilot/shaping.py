"""Jerk-limited kinematic target shaping for the built-in position controller.

ArduCopter never hands a raw destination to its position loops: take-off, LAND
descent, LOITER/BRAKE stops, RTL legs and GUIDED position / velocity targets move a
target point along a jerk-limited path (``AC_PosControl::input_pos_xyz`` /
``input_vel_accel_NE`` / ``input_pos_vel_accel_U`` through AP_Math/control.cpp's
``shape_pos_vel_accel`` and ``shape_vel_accel``), and the PID cascade tracks that point
with its velocity and acceleration as feed-forward. :class:`ShapedTarget` does the same,
for the horizontal plane and the vertical axis apart, with the WPNAV_* speed and
acceleration limits and PSC_JERK_NE / PSC_JERK_D; its :meth:`reference` is what the
``pid`` controller flies.

The shape this gives (measured on ArduCopter 4.7 SITL, 10 m position target at
WPNAV_ACCEL 2.5 m/s^2): the speed ramps in at the jerk limit, peaks near 3.3 m/s at half
way and the target stops on the destination, with no exponential tail.
"""

from __future__ import annotations

import math

from sitl.plant.attitude_laws import sqrt_controller
from stwind_companion.control.types import Reference, Vec3

JERK_XY_M_S3 = 5.0
"""PSC_JERK_NE default (AC_PosControl.cpp POSCONTROL_JERK_NE_MSSS)."""
JERK_Z_M_S3 = 5.0
"""PSC_JERK_D default (AC_PosControl.cpp POSCONTROL_JERK_D_MSSS)."""
POS_P = 1.0
"""PSC_NE_POS_P / PSC_D_POS_P defaults: the gain of the stopping-point estimate."""


def stopping_distance(speed: float, p: float, accel_max: float) -> float:
    """Distance to stop from ``speed`` (AP_Math ``stopping_distance``, the inverse of
    ``sqrt_controller``), as ``AC_PosControl::get_stopping_point_*`` uses it."""
    v = abs(speed)
    if accel_max <= 0.0:
        return v / p
    if v <= accel_max / p:
        return v / p
    return 0.5 * accel_max / (p * p) + v * v / (2.0 * accel_max)


def _shape_vel_accel(
    vel_in: float,
    vel: float,
    accel: float,
    accel_min: float,
    accel_max: float,
    jerk: float,
    dt: float,
    accel_in: float = 0.0,
) -> float:
    """control.cpp ``shape_vel_accel`` (1-D): the next acceleration toward ``vel_in``
    (and the input's own acceleration ``accel_in``)."""
    error = vel_in - vel
    kpa = jerk / accel_max if error > 0.0 else jerk / -accel_min
    target = min(accel_max, max(accel_min, sqrt_controller(error, kpa, jerk, dt))) + accel_in
    return accel + min(jerk * dt, max(-jerk * dt, target - accel))


def _shape_pos_vel_accel(
    pos_in: float,
    pos: float,
    vel: float,
    accel: float,
    vel_min: float,
    vel_max: float,
    accel_min: float,
    accel_max: float,
    jerk: float,
    dt: float,
    vel_in: float = 0.0,
    accel_in: float = 0.0,
) -> float:
    """control.cpp ``shape_pos_vel_accel`` (1-D): next acceleration toward an input
    moving at ``vel_in`` / ``accel_in``."""
    error = pos_in - pos
    if error > 0.0:
        tc_max, kpv = -0.5 * accel_min, 0.5 * jerk / -accel_min
    else:
        tc_max, kpv = 0.5 * accel_max, 0.5 * jerk / accel_max
    vel_target = min(vel_max, max(vel_min, sqrt_controller(error, kpv, tc_max, dt))) + vel_in
    return _shape_vel_accel(vel_target, vel, accel, accel_min, accel_max, jerk, dt, accel_in)


def _limit_length(x: float, y: float, limit: float) -> tuple[float, float]:
    n = math.hypot(x, y)
    return (x * limit / n, y * limit / n) if n > limit > 0.0 else (x, y)


def _shape_vel_accel_xy(
    vel_in, vel, accel, accel_max: float, jerk: float, dt: float, accel_in=(0.0, 0.0)
) -> tuple[float, float]:
    """control.cpp ``shape_vel_accel_xy`` (total not limited): next acceleration."""
    ex, ey = vel_in[0] - vel[0], vel_in[1] - vel[1]
    err = math.hypot(ex, ey)
    ax = ay = 0.0
    if err > 0.0:
        k = sqrt_controller(err, jerk / accel_max, jerk, dt) / err
        ax, ay = ex * k, ey * k
    ax, ay = _limit_length(ax, ay, accel_max)
    ax, ay = ax + accel_in[0], ay + accel_in[1]
    dx, dy = _limit_length(ax - accel[0], ay - accel[1], jerk * dt)
    return accel[0] + dx, accel[1] + dy


def _shape_pos_xy(
    pos_in,
    pos,
    vel,
    accel,
    vel_max: float,
    accel_max: float,
    jerk: float,
    dt: float,
    vel_in=(0.0, 0.0),
    accel_in=(0.0, 0.0),
) -> tuple[float, float]:
    """control.cpp ``shape_pos_vel_accel_xy``: next acceleration toward an input moving
    at ``vel_in`` / ``accel_in``."""
    ex, ey = pos_in[0] - pos[0], pos_in[1] - pos[1]
    err = math.hypot(ex, ey)
    vx = vy = 0.0
    if err > 0.0:
        k = sqrt_controller(err, 0.5 * jerk / accel_max, 0.5 * accel_max, dt) / err
        vx, vy = _limit_length(ex * k, ey * k, vel_max)
    return _shape_vel_accel_xy((vx + vel_in[0], vy + vel_in[1]), vel, accel, accel_max, jerk, dt, accel_in)


class ShapedTarget:
    """A target point (NED) moved toward goals or at commanded rates on jerk-limited paths."""

    def __init__(
        self, position_ned: Vec3, velocity_ned: Vec3 = (0.0, 0.0, 0.0), acceleration_ned: Vec3 = (0.0, 0.0, 0.0)
    ):
        self.set_state(position_ned, velocity_ned, acceleration_ned)

    def reference(self, yaw: float) -> Reference:
        return Reference(tuple(self.position), tuple(self.velocity), tuple(self.acceleration), yaw)

    def stopping_point(self, accel_xy: float, accel_z: float) -> Vec3:
        """Where the target comes to rest braking from its current velocity."""
        out = list(self.position)
        vx, vy, vz = self.velocity
        speed = math.hypot(vx, vy)
        if speed > 1e-9:
            d = stopping_distance(speed, POS_P, accel_xy)
            out[0] += vx / speed * d
            out[1] += vy / speed * d
        out[2] += math.copysign(stopping_distance(vz, POS_P, accel_z), vz)
        return tuple(out)

    def move_toward(
        self,
        goal: Vec3,
        speed_xy: float,
        accel_xy: float,
        speed_up: float,
        speed_down: float,
        accel_z: float,
        dt: float,
        jerk_xy: float = JERK_XY_M_S3,
        jerk_z: float = JERK_Z_M_S3,
    ) -> None:
        """One step toward ``goal`` (NED), as ``input_pos_xyz``: plane and vertical apart."""
        if dt <= 0.0:
            return
        ax, ay = _shape_pos_xy(goal, self.position, self.velocity, self.acceleration, speed_xy, accel_xy, jerk_xy, dt)
        az = _shape_pos_vel_accel(
            goal[2],
            self.position[2],
            self.velocity[2],
            self.acceleration[2],
            -speed_up,
            speed_down,
            -accel_z,
            accel_z,
            jerk_z,
            dt,
        )
        self._advance((ax, ay, az), dt)

    def follow(
        self,
        position_ned: Vec3,
        velocity_ned: Vec3,
        acceleration_ned: Vec3,
        speed_xy: float,
        accel_xy: float,
        speed_up: float,
        speed_down: float,
        accel_z: float,
        dt: float,
        jerk_xy: float = JERK_XY_M_S3,
        jerk_z: float = JERK_Z_M_S3,
    ) -> None:
        """One step onto a moving input, as ``input_pos_vel_accel_NE`` / ``_U``: the
        target closes on the input's position along a jerk-limited path and takes on its
        velocity and acceleration (it never jumps to them)."""
        if dt <= 0.0:
            return
        ax, ay = _shape_pos_xy(
            position_ned,
            self.position,
            self.velocity,
            self.acceleration,
            speed_xy,
            accel_xy,
            jerk_xy,
            dt,
            velocity_ned[:2],
            acceleration_ned[:2],
        )
        az = _shape_pos_vel_accel(
            position_ned[2],
            self.position[2],
            self.velocity[2],
            self.acceleration[2],
            -speed_up,
            speed_down,
            -accel_z,
            accel_z,
            jerk_z,
            dt,
            velocity_ned[2],
            acceleration_ned[2],
        )
        self._advance((ax, ay, az), dt)

    def move_at(
        self,
        velocity_ned: Vec3,
        accel_xy: float,
        accel_z: float,
        dt: float,
        jerk_xy: float = JERK_XY_M_S3,
        jerk_z: float = JERK_Z_M_S3,
    ) -> None:
        """One step with the target velocity shaped toward ``velocity_ned`` (``input_vel_accel``)."""
        if dt <= 0.0:
            return
        ax, ay = _shape_vel_accel_xy(velocity_ned, self.velocity, self.acceleration, accel_xy, jerk_xy, dt)
        az = _shape_vel_accel(velocity_ned[2], self.velocity[2], self.acceleration[2], -accel_z, accel_z, jerk_z, dt)
        self._advance((ax, ay, az), dt)

    def _advance(self, accel: Vec3, dt: float) -> None:
        """control.cpp ``update_pos_vel_accel``: integrate one step at ``accel``."""
        self.acceleration = list(accel)
        for i, a in enumerate(accel):
            self.position[i] += self.velocity[i] * dt + 0.5 * a * dt * dt
            self.velocity[i] += a * dt

    def set_state(self, position_ned: Vec3, velocity_ned: Vec3, acceleration_ned: Vec3 = (0.0, 0.0, 0.0)) -> None:
        """Take an externally given target (GUIDED position+velocity targets, controller init)."""
        self.position = [float(c) for c in position_ned]
        self.velocity = [float(c) for c in velocity_ned]
        self.acceleration = [float(c) for c in acceleration_ned]
