"""Reference trajectories shared by the simulator's scenarios and the app's missions.

Every trajectory maps time since its start (s) to a :class:`Reference` (NED position,
velocity, acceleration, yaw), analytically, so velocity and acceleration feed-forward
are exact. Positions are relative to ``origin_ned``: a mission started in the air
flies from where the vehicle is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

from stwind_companion.control.types import Reference, Vec3


class Trajectory(Protocol):
    duration_s: float

    def reference(self, t: float) -> Reference: ...


def _add(a: Sequence[float], b: Sequence[float]) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@dataclass(frozen=True)
class Hover:
    """Hold ``position_ned`` (relative to origin) with ``yaw``."""

    position_ned: Vec3 = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    duration_s: float = 30.0
    origin_ned: Vec3 = (0.0, 0.0, 0.0)

    def reference(self, t: float) -> Reference:
        return Reference(_add(self.origin_ned, self.position_ned), yaw=self.yaw)


@dataclass(frozen=True)
class Circle:
    """``paper-circle``: p = (R sin wt, R (1 - cos wt), 0) + origin.

    Starts at the origin moving north at R w (the paper's reference starts at speed with
    the vehicle at rest, hence a start-up transient); ``direction`` -1 flies it mirrored
    (west side).
    """

    radius_m: float = 3.0
    period_s: float = 20.0
    duration_s: float = 40.0
    direction: float = 1.0
    yaw: float = 0.0
    origin_ned: Vec3 = (0.0, 0.0, 0.0)

    def reference(self, t: float) -> Reference:
        w = 2.0 * math.pi / self.period_s
        r, d = self.radius_m, self.direction
        s, c = math.sin(w * t), math.cos(w * t)
        pos = (r * s, d * r * (1.0 - c), 0.0)
        vel = (r * w * c, d * r * w * s, 0.0)
        acc = (-r * w * w * s, d * r * w * w * c, 0.0)
        return Reference(_add(self.origin_ned, pos), vel, acc, self.yaw)


@dataclass(frozen=True)
class Figure8:
    """Horizontal figure eight (lemniscate of Gerono): x = A sin wt, y = (A/2) sin 2wt."""

    size_m: float = 3.0
    period_s: float = 20.0
    duration_s: float = 40.0
    yaw: float = 0.0
    origin_ned: Vec3 = (0.0, 0.0, 0.0)

    def reference(self, t: float) -> Reference:
        w = 2.0 * math.pi / self.period_s
        a = self.size_m
        pos = (a * math.sin(w * t), 0.5 * a * math.sin(2 * w * t), 0.0)
        vel = (a * w * math.cos(w * t), a * w * math.cos(2 * w * t), 0.0)
        acc = (-a * w * w * math.sin(w * t), -2.0 * a * w * w * math.sin(2 * w * t), 0.0)
        return Reference(_add(self.origin_ned, pos), vel, acc, self.yaw)


@dataclass(frozen=True)
class Waypoints:
    """Straight legs between points at constant ``speed_m_s``, then hold the last point.

    ``points_ned`` are relative to ``origin_ned``; the first point is where the
    trajectory starts. Velocity steps at the corners (like the paper's line,
    ``paper-line``); the controllers' feed-forward sees the exact leg velocity.
    """

    points_ned: tuple[Vec3, ...]
    speed_m_s: float = 0.5
    hold_s: float = 5.0
    yaw: float = 0.0
    origin_ned: Vec3 = (0.0, 0.0, 0.0)
    _legs: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.points_ned) < 1:
            raise ValueError("waypoints: need at least one point")
        if not self.speed_m_s > 0.0:
            raise ValueError("waypoints: speed_m_s must be > 0")
        legs, t0 = [], 0.0
        for a, b in zip(self.points_ned, self.points_ned[1:]):
            length = math.dist(a, b)
            if length == 0.0:
                continue
            legs.append((t0, length / self.speed_m_s, a, tuple((bi - ai) / length for ai, bi in zip(a, b))))
            t0 += length / self.speed_m_s
        object.__setattr__(self, "_legs", tuple(legs))
        object.__setattr__(self, "_travel_s", t0)

    @property
    def duration_s(self) -> float:
        return self._travel_s + self.hold_s  # type: ignore[attr-defined]

    def reference(self, t: float) -> Reference:
        for t0, dur, start, unit in self._legs:
            if t < t0 + dur:
                tau = max(0.0, t - t0)
                d = self.speed_m_s * tau
                pos = tuple(s + u * d for s, u in zip(start, unit))
                vel = tuple(u * self.speed_m_s for u in unit)
                return Reference(_add(self.origin_ned, pos), vel, (0.0, 0.0, 0.0), self.yaw)  # type: ignore[arg-type]
        return Reference(_add(self.origin_ned, self.points_ned[-1]), yaw=self.yaw)


def line(
    start_ned: Vec3, end_ned: Vec3, speed_m_s: float, hold_s: float, origin_ned: Vec3 = (0.0, 0.0, 0.0)
) -> Waypoints:
    """A straight line at constant speed, then hold (``paper-line``, docs/method.md#scenarios-and-metrics)."""
    return Waypoints((start_ned, end_ned), speed_m_s=speed_m_s, hold_s=hold_s, origin_ned=origin_ned)


def join_from_state(
    base: Trajectory, state, t_start: float, engagement, acceleration_ned: Vec3 = (0.0, 0.0, 0.0)
) -> Join:
    """``base`` joined from a :class:`~stwind_companion.control.types.VehicleState` at
    mission time ``t_start`` with the limits of the config's ``controller.engagement``."""
    start = Reference(tuple(state.position_ned), tuple(state.velocity_ned), tuple(acceleration_ned))  # type: ignore[arg-type]
    return Join(base, start, t_start, engagement.accel_max_m_s2, engagement.jerk_max_m_s3)


JOIN_RATES_1_S = tuple(3.0 * 0.85**k for k in range(20))
"""Candidate decay rates lambda of the join (1/s), fastest first: 3.0 down to 0.14."""


def _decay_derivative(coeffs: tuple[float, float, float], rate: float) -> tuple[float, float, float]:
    """d/dt of (c0 + c1 t + c2 t^2) e^(-rate t), as the same form's coefficients."""
    c0, c1, c2 = coeffs
    return (c1 - rate * c0, 2.0 * c2 - rate * c1, -rate * c2)


def _poly(coeffs: tuple[float, float, float], t: float) -> float:
    return coeffs[0] + t * (coeffs[1] + t * coeffs[2])


@dataclass(frozen=True)
class Join:
    """``base`` joined from the vehicle's state: bumpless engagement.

    The reference is ``base(t)`` plus an offset that starts at ``start - base(t_start)``
    (position, velocity and acceleration) and dies out as a critically damped third-order
    response, e(t) = (c0 + c1 t + c2 t^2) e^(-lambda t): at ``t_start`` the reference IS
    the vehicle's state, and it reaches the mission smoothly, with the offset's
    acceleration and jerk inside the given limits (the job ArduCopter's ``AC_PosControl``
    input shaping does for its own targets). lambda is the fastest candidate that keeps
    both limits over the whole join (checked on a grid once, at construction); where even
    the slowest cannot (the vehicle is already accelerating harder than the limit), the
    slowest is used. Times are those of ``base`` (mission time).
    """

    base: Trajectory
    start: Reference
    t_start: float = 0.0
    accel_max_m_s2: float = 1.0
    jerk_max_m_s3: float = 2.0
    rate_1_s: float = field(init=False)
    _coeffs: tuple = field(init=False, repr=False, compare=False)
    _vel_coeffs: tuple = field(init=False, repr=False, compare=False)
    _acc_coeffs: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        b = self.base.reference(self.t_start)
        e0 = [s - m for s, m in zip(self.start.position_ned, b.position_ned)]
        e1 = [s - m for s, m in zip(self.start.velocity_ned, b.velocity_ned)]
        e2 = [s - m for s, m in zip(self.start.acceleration_ned, b.acceleration_ned)]
        chosen = None
        for rate in JOIN_RATES_1_S:
            coeffs = tuple(
                (p, v + rate * p, 0.5 * (a + 2.0 * rate * v + rate * rate * p)) for p, v, a in zip(e0, e1, e2)
            )
            chosen = (rate, coeffs)
            if self._within_limits(rate, coeffs):
                break
        rate, coeffs = chosen
        vel_coeffs = tuple(_decay_derivative(c, rate) for c in coeffs)
        object.__setattr__(self, "rate_1_s", rate)
        object.__setattr__(self, "_coeffs", coeffs)
        # the derivatives' coefficients, once: reference() runs every cycle of the join
        object.__setattr__(self, "_vel_coeffs", vel_coeffs)
        object.__setattr__(self, "_acc_coeffs", tuple(_decay_derivative(c, rate) for c in vel_coeffs))

    def _within_limits(self, rate: float, coeffs) -> bool:
        acc = [_decay_derivative(_decay_derivative(c, rate), rate) for c in coeffs]
        jerk = [_decay_derivative(c, rate) for c in acc]
        for k in range(161):
            t = k * 0.05 / rate  # 0 to 8 time constants
            decay = math.exp(-rate * t)
            if math.hypot(*(_poly(c, t) for c in acc)) * decay > self.accel_max_m_s2 + 1e-12:
                return False
            if math.hypot(*(_poly(c, t) for c in jerk)) * decay > self.jerk_max_m_s3 + 1e-12:
                return False
        return True

    @property
    def duration_s(self) -> float:
        return self.base.duration_s

    def reference(self, t: float) -> Reference:
        ref = self.base.reference(t)
        tau = max(0.0, t - self.t_start)
        decay = math.exp(-self.rate_1_s * tau)
        if decay < 1e-9:
            return ref
        # written out: this runs every cycle of a join that can last most of a flight
        (p0, p1, p2), (v0, v1, v2), (a0, a1, a2) = ref.position_ned, ref.velocity_ned, ref.acceleration_ned
        (x, y, z), (vx, vy, vz), (ax, ay, az) = self._coeffs, self._vel_coeffs, self._acc_coeffs
        return Reference(
            (
                p0 + (x[0] + tau * (x[1] + tau * x[2])) * decay,
                p1 + (y[0] + tau * (y[1] + tau * y[2])) * decay,
                p2 + (z[0] + tau * (z[1] + tau * z[2])) * decay,
            ),
            (
                v0 + (vx[0] + tau * (vx[1] + tau * vx[2])) * decay,
                v1 + (vy[0] + tau * (vy[1] + tau * vy[2])) * decay,
                v2 + (vz[0] + tau * (vz[1] + tau * vz[2])) * decay,
            ),
            (
                a0 + (ax[0] + tau * (ax[1] + tau * ax[2])) * decay,
                a1 + (ay[0] + tau * (ay[1] + tau * ay[2])) * decay,
                a2 + (az[0] + tau * (az[1] + tau * az[2])) * decay,
            ),
            ref.yaw,
        )
