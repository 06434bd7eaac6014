"""ArduCopter's flight-mode numbers (docs/arducopter.md#modes-and-mode-changes).

The one definition of the Copter mode numbers on the fake autopilot's side (the
companion, which never imports ``sitl``, has its own table in
``stwind_companion/mavlink/telemetry.py``). Only the modes the fake firmware flies are
listed; any other number is refused the way ArduCopter refuses a mode it was built
without ("No such mode", COMMAND_ACK FAILED).
"""

from __future__ import annotations

import enum


class Mode(enum.IntEnum):
    """``HEARTBEAT.custom_mode`` values (ArduCopter/mode.h ``Mode::Number``)."""

    STABILIZE = 0
    ALT_HOLD = 2
    GUIDED = 4
    LOITER = 5
    RTL = 6
    LAND = 9
    BRAKE = 17
    GUIDED_NOGPS = 20


def mode_from_number(number: float) -> Mode | None:
    """The mode for a custom_mode number, or None if the fake firmware has no such mode."""
    try:
        return Mode(int(number))
    except (ValueError, OverflowError):
        return None
