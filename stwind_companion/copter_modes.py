"""ArduCopter's flight-mode numbers: the one table, for the companion and the fake autopilot.

``HEARTBEAT.custom_mode`` and MAV_CMD_DO_SET_MODE's custom mode carry these numbers
(ArduCopter/mode.h ``Mode::Number``; docs/arducopter.md#modes-and-mode-changes).
"""

from __future__ import annotations

import enum


class CopterMode(enum.IntEnum):
    """ArduCopter/mode.h ``enum class Number``."""

    STABILIZE = 0
    ACRO = 1
    ALT_HOLD = 2
    AUTO = 3
    GUIDED = 4
    LOITER = 5
    RTL = 6
    CIRCLE = 7
    LAND = 9
    DRIFT = 11
    SPORT = 13
    FLIP = 14
    AUTOTUNE = 15
    POSHOLD = 16
    BRAKE = 17
    THROW = 18
    AVOID_ADSB = 19
    GUIDED_NOGPS = 20
    SMART_RTL = 21
    FLOWHOLD = 22
    FOLLOW = 23
    ZIGZAG = 24
    SYSTEMID = 25
    AUTOROTATE = 26
    AUTO_RTL = 27
    TURTLE = 28


GUIDED_MODES = frozenset({CopterMode.GUIDED, CopterMode.GUIDED_NOGPS})
"""The modes in which ArduCopter takes SET_ATTITUDE_TARGET (ModeGuided and its NOGPS child)."""


def mode_name(custom_mode: int) -> str:
    """The mode's name, or ``MODE<n>`` for a number this table does not know."""
    try:
        return CopterMode(custom_mode).name
    except ValueError:
        return f"MODE{custom_mode}"
