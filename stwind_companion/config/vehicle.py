"""The vehicle profile and the limits on what the controllers command it (docs/method.md#vehicle-profile).

The owner gives the mass and, if known, the max thrust or thrust-to-weight; the thrust
limits are fractions of the weight and of the max thrust, resolved to newtons by the
loader (:mod:`stwind_companion.config.loader`).
"""

from __future__ import annotations

import math

from stwind_companion import frames
from stwind_companion.typedconfig import num, schema

THRUST_TO_WEIGHT_RANGE = (1.2, 6.0)
"""Thrust-to-weight ratios a flyable multicopter has: below 1.2 there is no margin to
climb or tilt into wind, above 6 the figure is a typo (racing quads reach ~10 but carry
no companion)."""


@schema
class VehicleConfig:
    """The vehicle as its owner knows it (docs/method.md#vehicle-profile).

    ``mass_kg`` is the one figure every owner must give (take-off mass, weighed).
    ``max_thrust_n`` (the sum of the motors' static thrust at full throttle, from the
    motor/prop tables) overrides ``thrust_to_weight``, the ratio assumed otherwise;
    after loading both hold the same, resolved figure.
    """

    mass_kg: float = num()
    thrust_to_weight: float = num(gt=0)
    max_thrust_n: float | None = num(gt=0)

    @property
    def weight_n(self) -> float:
        return self.mass_kg * frames.GRAVITY_M_S2


@schema
class LimitsConfig:
    """Hard limits on every command the controllers produce.

    The thrust range is given relative to the vehicle: ``thrust_min_fraction_of_weight``
    of its weight and ``thrust_max_fraction_of_max_thrust`` of its max thrust; the
    ``thrust_min_n`` / ``thrust_max_n`` keys (null by default) override them in N. After
    loading ``thrust_min_n`` / ``thrust_max_n`` hold the resolved newtons.
    """

    angle_max_deg: float = num(gt=0, lt=80)
    thrust_min_fraction_of_weight: float = num(gt=0, lt=1)
    thrust_max_fraction_of_max_thrust: float = num(gt=0, lt=1)
    thrust_min_n: float | None = num(gt=0)
    thrust_max_n: float | None = num(gt=0)
    tilt_rate_max_deg_s: float = num(gt=0, le=2000)
    thrust_range_time_s: float = num(gt=0, le=10)

    @property
    def angle_max_rad(self) -> float:
        return math.radians(self.angle_max_deg)

    @property
    def tilt_rate_max_rad_s(self) -> float:
        return math.radians(self.tilt_rate_max_deg_s)

    @property
    def thrust_rate_max_n_s(self) -> float:
        """Fastest thrust change commanded: the whole range in ``thrust_range_time_s``."""
        if self.thrust_min_n is None or self.thrust_max_n is None:
            raise ValueError("limits.thrust_min_n / thrust_max_n are resolved to N by load_config")
        return (self.thrust_max_n - self.thrust_min_n) / self.thrust_range_time_s


@schema
class ThrustScaleConfig:
    """Online thrust-scale estimate (docs/method.md#thrust-mapping): corrects a stale MOT_THST_HOVER."""

    time_constant_s: float = num(gt=0)
    max_correction: float = num(gt=0, lt=1)
    max_accel_m_s2: float = num(gt=0)
