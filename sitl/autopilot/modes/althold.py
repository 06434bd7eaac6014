"""ALT_HOLD (ArduCopter/mode_althold.cpp) with the pilot's sticks centred.

Level at the held heading, climb rate 0 on the altitude loop; drifts with the wind.
"""

from __future__ import annotations

from sitl.autopilot.modes.base import FlightMode, ModeOutput
from sitl.autopilot.modes.numbers import Mode
from stwind_companion.control import VehicleState


class ModeAltHold(FlightMode):
    number = Mode.ALT_HOLD

    def init(self, state: VehicleState) -> None:
        self.fw.reset_altitude_target()

    def run(self, state: VehicleState, dt: float) -> ModeOutput:
        return self.fly_level_climb(state, self.fw.yaw_hold, 0.0, dt)
