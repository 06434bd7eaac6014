"""BRAKE (ArduCopter/mode_brake.cpp): LOITER's stop and hold at BRAKE_MODE_DECEL_RATE,
not armable from a ground station."""

from __future__ import annotations

from sitl.autopilot.modes.loiter import ModeLoiter
from sitl.autopilot.modes.numbers import Mode

BRAKE_DECEL_M_S2 = 7.5
"""mode_brake.cpp BRAKE_MODE_DECEL_RATE (750 cm/s^2)."""


class ModeBrake(ModeLoiter):
    number = Mode.BRAKE
    allows_arming = False

    def decel_m_s2(self) -> float:
        return BRAKE_DECEL_M_S2
