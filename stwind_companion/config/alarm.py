"""The wind alarm's levels and hold times (docs/method.md#wind-alarm)."""

from __future__ import annotations

import math

from stwind_companion import frames
from stwind_companion.typedconfig import num, schema


@schema
class AlarmConfig:
    """Wind alarm thresholds on |F_hat_xy| (docs/method.md#wind-alarm).

    By default the levels are fractions of LAND's capacity m g tan(ANGLE_MAX), with the
    ANGLE_MAX the autopilot reports on connect: they fit any vehicle. ``warn_force_n``
    and ``alarm_force_n`` (both, or neither; null by default) fix them in N instead.
    """

    warn_fraction: float = num(gt=0, lt=1)
    warn_hold_s: float = num(ge=0)
    alarm_fraction: float = num(gt=0, lt=1)
    alarm_hold_s: float = num(ge=0)
    warn_force_n: float | None = num(gt=0)
    alarm_force_n: float | None = num(gt=0)

    @property
    def relative(self) -> bool:
        """True when the levels follow the capacity (no explicit newtons)."""
        return self.alarm_force_n is None

    def levels_n(self, mass_kg: float, angle_max_rad: float) -> tuple[float, float]:
        """(warning, alarm) in N for a vehicle of ``mass_kg`` whose LAND leans up to ``angle_max_rad``."""
        if self.warn_force_n is not None and self.alarm_force_n is not None:  # the loader wants both or neither
            return self.warn_force_n, self.alarm_force_n
        capacity = mass_kg * frames.GRAVITY_M_S2 * math.tan(angle_max_rad)  # what LAND holds
        return self.warn_fraction * capacity, self.alarm_fraction * capacity
