"""Reference trajectories shared by the simulator's scenarios and the app's missions.

Every trajectory maps time since its start (s) to a :class:`Reference` (NED position,
velocity, acceleration, yaw), analytically, so velocity and acceleration feed-forward
are exact. Positions are relative to ``origin_ned``: a mission started in the air
flies from where the vehicle is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, Sequence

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
    """SPEC 7 ``paper-circle``: p = (R sin wt, R (1 - cos wt), 0) + origin.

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
    trajectory starts. Velocity steps at the corners (like the paper's line, SPEC 7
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


def line(start_ned: Vec3, end_ned: Vec3, speed_m_s: float, hold_s: float, origin_ned: Vec3 = (0.0, 0.0, 0.0)) -> Waypoints:
    """A straight line at constant speed, then hold (SPEC 7 ``paper-line``)."""
    return Waypoints((start_ned, end_ned), speed_m_s=speed_m_s, hold_s=hold_s, origin_ned=origin_ned)
