"""ArduPilot Lua scripts the fake firmware runs, as native Python (docs/arducopter.md#companion-watchdog).

The real firmware runs a script from ``APM/scripts/`` (``scripts/`` beside SITL) when
SCR_ENABLE is 1. The fake knows one, the companion's own watchdog
(``stwind_companion/service/stwind_watchdog.lua``), run when
``autopilot.companion_watchdog`` is true: it does what its Lua source does, with the same
parameters and texts.
"""

from __future__ import annotations

import logging

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot.modes.numbers import Mode
from sitl.autopilot.params import REAL32, Parameter

logger = logging.getLogger(__name__)

SCRIPT_START_S = 3.0
"""Vehicle time after boot at which scripts start (AP_Scripting's thread waits for the
vehicle's own start-up; on SITL the watchdog's parameters appear within seconds)."""


class CompanionWatchdog:
    """``stwind_watchdog.lua``: armed in GUIDED, once SET_ATTITUDE_TARGETs have come,
    STW_WD_TMO s without one switch to mode STW_WD_MODE (BRAKE) and say so."""

    def __init__(self, firmware):
        self.fw = firmware
        self.started = False
        self._last_setpoint_s: float | None = None

    def _start(self) -> None:
        params = self.fw.params
        params.add(Parameter("STW_WD_TMO", REAL32, 0.3, -3.4e38, 3.4e38))
        params.add(Parameter("STW_WD_MODE", REAL32, float(Mode.BRAKE), -3.4e38, 3.4e38))
        self.fw.text(mavlink.MAV_SEVERITY_INFO, "STW watchdog running")
        self.started = True

    def on_attitude_target(self) -> None:
        if self.started:
            self._last_setpoint_s = self.fw.time_boot_s

    def step(self) -> None:
        fw = self.fw
        now = fw.time_boot_s
        if not self.started:
            if now >= SCRIPT_START_S:
                self._start()
            return
        if not fw.armed or fw.mode != Mode.GUIDED:
            self._last_setpoint_s = None
            return
        if self._last_setpoint_s is None or now - self._last_setpoint_s <= fw.params.get("STW_WD_TMO"):
            return
        quiet_s = now - self._last_setpoint_s
        self._last_setpoint_s = None
        mode = int(fw.params.get("STW_WD_MODE"))
        if fw.set_mode(mode):
            fw.text(mavlink.MAV_SEVERITY_WARNING, f"STW watchdog: no setpoint for {quiet_s:.2f} s, mode {mode}")
        else:
            fw.text(mavlink.MAV_SEVERITY_ERROR, f"STW watchdog: no setpoint for {quiet_s:.2f} s, mode {mode} refused")
