"""Kinematic target shaping for the built-in position controller (AC_PosControl-like).

ArduCopter never hands a raw destination to its position loops: take-off, LAND
descent, LOITER/BRAKE stops, RTL legs and a position-only GUIDED target move a target
point with limited speed and acceleration (``sqrt_controller`` + ``shape_vel_accel``),
and the PID cascade tracks that point with its velocity and acceleration as
feed-forward. :class:`ShapedTarget` does the same, per horizontal plane and vertical
axis, with the WPNAV_* limits; its :meth:`reference` is what the ``pid`` controller flies.
"""

from __future__ import annotations

import math

from stwind_companion.control.types import Reference, Vec3


def sqrt_controller(error: float, p: float, accel_max: float) -> float:
    """AP_Math sqrt_controller: linear (gain ``p``) near zero, sqrt(2 a |e|) beyond."""
    if accel_max <= 0.0:
        return p * error
    linear_dist = accel_max / (p * p)
    if abs(error) <= linear_dist:
        return p * error
    return math.copysign(math.sqrt(2.0 * accel_max * (abs(error) - 0.5 * linear_dist)), error)


def stopping_distance(speed: float, p: float, accel_max: float) -> float:
    """Distance the target needs to stop from ``speed`` (inverse of :func:`sqrt_controller`)."""
    v = abs(speed)
    if v <= accel_max / p:
        return v / p
    return 0.5 * accel_max / (p * p) + v * v / (2.0 * accel_max)


class ShapedTarget:
    """A target point (NED) moved toward goals or at commanded rates with limits."""

    def __init__(self, position_ned: Vec3, velocity_ned: Vec3 = (0.0, 0.0, 0.0), pos_p: float = 1.0):
        self.position = [float(c) for c in position_ned]
        self.velocity = [float(c) for c in velocity_ned]
        self.acceleration = [0.0, 0.0, 0.0]
        self.pos_p = pos_p

    def reference(self, yaw: float) -> Reference:
        return Reference(tuple(self.position), tuple(self.velocity), tuple(self.acceleration), yaw)

    def stopping_point(self, accel_xy: float, accel_z: float) -> Vec3:
        """Where the target comes to rest braking from its current velocity."""
        out = list(self.position)
        vx, vy, vz = self.velocity
        speed = math.hypot(vx, vy)
        if speed > 1e-9:
            d = stopping_distance(speed, self.pos_p, accel_xy)
            out[0] += vx / speed * d
            out[1] += vy / speed * d
        out[2] += math.copysign(stopping_distance(vz, self.pos_p, accel_z), vz)
        return tuple(out)

    def move_toward(self, goal: Vec3, speed_xy: float, accel_xy: float, speed_up: float, speed_down: float, accel_z: float, dt: float) -> None:
        """One step toward ``goal`` (NED): horizontal plane and vertical axis shaped apart."""
        dx, dy = goal[0] - self.position[0], goal[1] - self.position[1]
        dist = math.hypot(dx, dy)
        want = min(speed_xy, sqrt_controller(dist, self.pos_p, accel_xy))
        vx_des, vy_des = (dx / dist * want, dy / dist * want) if dist > 1e-9 else (0.0, 0.0)
        vz_des = sqrt_controller(goal[2] - self.position[2], self.pos_p, accel_z)
        vz_des = min(speed_down, max(-speed_up, vz_des))
        self.move_at((vx_des, vy_des, vz_des), accel_xy, accel_z, dt)

    def move_at(self, velocity_ned: Vec3, accel_xy: float, accel_z: float, dt: float) -> None:
        """One step with the target velocity slewed toward ``velocity_ned``."""
        if dt <= 0.0:
            return
        dvx, dvy = velocity_ned[0] - self.velocity[0], velocity_ned[1] - self.velocity[1]
        dv = math.hypot(dvx, dvy)
        limit = accel_xy * dt
        if dv > limit:
            dvx, dvy = dvx * limit / dv, dvy * limit / dv
        dvz = min(accel_z * dt, max(-accel_z * dt, velocity_ned[2] - self.velocity[2]))
        self.acceleration = [dvx / dt, dvy / dt, dvz / dt]
        for i, dvi in enumerate((dvx, dvy, dvz)):
            v_old = self.velocity[i]
            self.velocity[i] = v_old + dvi
            self.position[i] += 0.5 * (v_old + self.velocity[i]) * dt

    def set_state(self, position_ned: Vec3, velocity_ned: Vec3, acceleration_ned: Vec3 = (0.0, 0.0, 0.0)) -> None:
        """Take an externally given target (GUIDED position+velocity targets)."""
        self.position = [float(c) for c in position_ned]
        self.velocity = [float(c) for c in velocity_ned]
        self.acceleration = [float(c) for c in acceleration_ned]
