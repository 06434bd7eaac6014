"""State, reference and command types of the controller core (the public API).

Vectors are 3-tuples of floats in NED (m, m/s, m/s^2); angles in rad (ZYX Euler, FRD
body). Tuples rather than numpy arrays: the core runs at 50-100 Hz on a Raspberry Pi,
where numpy's per-call overhead on 3-vectors costs more than the arithmetic. The state,
reference and command are named tuples, immutable like frozen dataclasses: several are
made every cycle, and a frozen dataclass costs three times as much to build (2.3 against
0.8 us each on the development machine).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import NamedTuple

Vec3 = tuple[float, float, float]

MAX_GAP_S = 0.5
"""Samples further apart than this (s of vehicle time) are not integrated across: the
loop was interrupted (a link loss, a stall), so integrators, observers and the
telemetry's jump check restart from the new sample instead."""
MIN_THRUST_COSINE = 0.5
"""Floor on cos(phi) cos(theta) wherever thrust and its vertical share are related
(the 1/(cos cos) compensation, or thrust inferred from the vertical dynamics): 60 deg."""
ZERO3: Vec3 = (0.0, 0.0, 0.0)
NO_DIAGNOSTICS: Mapping[str, float] = MappingProxyType({})


def all_finite(values: tuple[float, ...]) -> bool:
    """Whether every value is finite, from their sum: a NaN or an infinity makes it NaN or
    infinite. (Finite values whose sum overflows, beyond 1e308, count as not finite: no
    state or command of a vehicle is near that.) One C-level sum instead of a generator
    per value: this runs on every sample and every command."""
    return math.isfinite(sum(values))


class VehicleState(NamedTuple):
    """What the state estimate says at ``time_s`` (from telemetry timestamps)."""

    time_s: float
    position_ned: Vec3
    velocity_ned: Vec3
    roll: float
    pitch: float
    yaw: float
    body_rates: Vec3 = ZERO3

    def is_finite(self) -> bool:
        return all_finite(
            (self.time_s, *self.position_ned, *self.velocity_ned, self.roll, self.pitch, self.yaw, *self.body_rates)
        )


class Reference(NamedTuple):
    """Trajectory reference: p_r, v_r, a_r (NED) and the yaw reference psi_r."""

    position_ned: Vec3
    velocity_ned: Vec3 = ZERO3
    acceleration_ned: Vec3 = ZERO3
    yaw: float = 0.0


class AttitudeThrustCommand(NamedTuple):
    """Outer-loop output: attitude target (rad, ZYX Euler NED/FRD) and collective thrust (N)."""

    roll: float
    pitch: float
    yaw: float
    thrust_n: float
    diagnostics: Mapping[str, float] = NO_DIAGNOSTICS

    @property
    def tilt(self) -> float:
        """Tilt of the commanded thrust axis from vertical, rad."""
        return math.acos(max(-1.0, min(1.0, math.cos(self.roll) * math.cos(self.pitch))))
