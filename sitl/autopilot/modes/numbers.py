"""ArduCopter's flight-mode numbers (docs/arducopter.md#modes-and-mode-changes).

The numbers come from the one table, ``stwind_companion/copter_modes.py``; only the
modes the fake firmware flies are listed here; any other number is refused the way ArduCopter refuses a mode it was built
without ("No such mode", COMMAND_ACK FAILED).
"""

from __future__ import annotations

import enum

from stwind_companion.copter_modes import CopterMode


class Mode(enum.IntEnum):
    """``HEARTBEAT.custom_mode`` values (ArduCopter/mode.h ``Mode::Number``)."""

    STABILIZE = CopterMode.STABILIZE
    ALT_HOLD = CopterMode.ALT_HOLD
    GUIDED = CopterMode.GUIDED
    LOITER = CopterMode.LOITER
    RTL = CopterMode.RTL
    LAND = CopterMode.LAND
    BRAKE = CopterMode.BRAKE
    GUIDED_NOGPS = CopterMode.GUIDED_NOGPS


def mode_from_number(number: float) -> Mode | None:
    """The mode for a custom_mode number, or None if the fake firmware has no such mode."""
    try:
        return Mode(int(number))
    except (ValueError, OverflowError):
        return None
