"""The fake firmware's flight modes, one class each (ArduCopter/mode.h, ``mode_*.cpp``).

:data:`MODES` is the registry: ``HEARTBEAT.custom_mode`` number -> mode class. A number
with no class is refused as ArduCopter refuses a mode it was built without. The numbers
are :class:`~sitl.autopilot.modes.numbers.Mode`; the contract a mode implements is
:class:`~sitl.autopilot.modes.base.FlightMode`.
"""

from __future__ import annotations

from sitl.autopilot.modes.althold import ModeAltHold
from sitl.autopilot.modes.base import FlightMode, ModeOutput
from sitl.autopilot.modes.brake import ModeBrake
from sitl.autopilot.modes.guided import ModeGuided, ModeGuidedNoGps
from sitl.autopilot.modes.land import ModeLand
from sitl.autopilot.modes.loiter import ModeLoiter
from sitl.autopilot.modes.numbers import Mode, mode_from_number
from sitl.autopilot.modes.rtl import ModeRTL
from sitl.autopilot.modes.stabilize import ModeStabilize

MODES: dict[Mode, type[FlightMode]] = {
    cls.number: cls
    for cls in (ModeStabilize, ModeAltHold, ModeGuided, ModeLoiter, ModeRTL, ModeLand, ModeBrake, ModeGuidedNoGps)
}
if set(MODES) != set(Mode):
    raise ImportError(f"flight modes without a class: {sorted(set(Mode) - set(MODES))}")

__all__ = ["MODES", "FlightMode", "Mode", "ModeOutput", "mode_from_number"]
