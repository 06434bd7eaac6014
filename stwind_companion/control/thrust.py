"""Collective thrust (N) <-> the normalized value on the wire, and its scale (docs/method.md#thrust-mapping).

With GUID_OPTIONS bit 3, ArduCopter reads SET_ATTITUDE_TARGET.thrust as collective
thrust in [0, 1] of the maximum; its mixer linearizes the motor curve (so the companion
does NOT invert MOT_THST_EXPO) and it applies angle boost, dividing by the cosine of the
target tilt. The STA law's T already contains 1/(cos phi cos theta), so the value sent is
T cos(tilt_r) / T_max.

T_max is not reported: hover gives T_max ~ m g / MOT_THST_HOVER, and the reported hover
can be 10-25 % stale. :class:`ThrustScaleEstimator` learns the ratio of the thrust
actually produced to the thrust commanded from the vertical dynamics and corrects the
mapping, so the observer's known input, and so the force estimate, stays right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stwind_companion.frames import GRAVITY_M_S2


@dataclass
class ThrustMapping:
    """T (N) <-> normalized thrust in [0, 1] for an autopilot with angle boost.

    ``max_thrust_n`` is the assumed T_max; ``scale`` the learned ratio produced/commanded
    under that assumption (1 = the assumption is right).
    """

    max_thrust_n: float
    scale: float = 1.0

    @classmethod
    def from_hover_throttle(cls, mass_kg: float, hover_throttle: float) -> ThrustMapping:
        if not 0.0 < hover_throttle < 1.0:
            raise ValueError(f"hover throttle must be in (0, 1), got {hover_throttle}")
        return cls(mass_kg * GRAVITY_M_S2 / hover_throttle)

    def to_normalized(self, thrust_n: float, target_tilt_rad: float, boost: bool = True) -> float:
        """Value for SET_ATTITUDE_TARGET.thrust; the autopilot's boost then restores T."""
        c = max(0.1, math.cos(target_tilt_rad)) if boost else 1.0  # ArduCopter clamps cos at 0.1
        value = thrust_n * c / (self.max_thrust_n * self.scale)
        return min(1.0, max(0.0, value))

    def from_normalized(self, value: float, target_tilt_rad: float, boost: bool = True) -> float:
        """Inverse of :meth:`to_normalized` (thrust in N the autopilot will produce)."""
        c = max(0.1, math.cos(target_tilt_rad)) if boost else 1.0
        return value * self.max_thrust_n * self.scale / c


class ThrustScaleEstimator:
    """Learns k = (thrust produced) / (thrust commanded) from the vertical dynamics.

    m a_z = m g - k T cos(phi) cos(theta) (NED, vertical wind force neglected), so over a
    window k = m (g - a_z) / (T cos phi cos theta). Numerator and denominator are
    low-pass filtered separately (a_z enters as the velocity change over each step, so
    velocity noise does not accumulate), and only while |a_z| is small and the vehicle is
    flying: this is the "level unaccelerated flight" estimate, usable through
    slow manoeuvres. ``update`` returns the current k, clamped to 1 +- ``max_correction``.
    """

    def __init__(self, mass_kg: float, time_constant_s: float, max_correction: float, max_accel_m_s2: float):
        self.mass_kg = mass_kg
        self.time_constant_s = time_constant_s
        self.max_correction = max_correction
        self.max_accel_m_s2 = max_accel_m_s2
        self.reset()

    @classmethod
    def from_config(cls, config) -> ThrustScaleEstimator:
        ts = config.thrust_scale
        return cls(config.vehicle.mass_kg, ts.time_constant_s, ts.max_correction, ts.max_accel_m_s2)

    def reset(self) -> None:
        self.scale = 1.0
        self._num = 0.0
        self._den = 0.0
        self._vz_prev: float | None = None

    def update(self, vz_m_s: float, thrust_nominal_n: float | None, roll: float, pitch: float, dt: float) -> float:
        """One sample: measured NED vz now and the thrust requested over the last step.

        ``thrust_nominal_n`` is what the value sent means under the ASSUMED T_max (scale
        1, i.e. :meth:`ThrustMapping.from_normalized` with ``scale`` = 1), so the ratio
        learned is the absolute correction; ``None`` (nothing requested, e.g. the
        autopilot flying) only keeps the velocity history current.
        """
        vz_prev, self._vz_prev = self._vz_prev, vz_m_s
        if vz_prev is None or dt <= 0.0 or thrust_nominal_n is None:
            return self.scale
        a_z = (vz_m_s - vz_prev) / dt
        tilt_c = math.cos(roll) * math.cos(pitch)
        if abs(a_z) > self.max_accel_m_s2 or thrust_nominal_n * tilt_c < 0.3 * self.mass_kg * GRAVITY_M_S2:
            return self.scale
        alpha = min(1.0, dt / self.time_constant_s)
        self._num += alpha * (self.mass_kg * (GRAVITY_M_S2 - a_z) - self._num)
        self._den += alpha * (thrust_nominal_n * tilt_c - self._den)
        if self._den > 0.0:
            lo, hi = 1.0 - self.max_correction, 1.0 + self.max_correction
            self.scale = min(hi, max(lo, self._num / self._den))
        return self.scale
