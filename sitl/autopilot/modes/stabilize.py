"""STABILIZE (ArduCopter/mode_stabilize.cpp) with the pilot's sticks centred.

Level at the held heading, throttle = the centre-stick throttle MOT_THST_HOVER (the
reported, possibly stale value, so it drifts in altitude as a real one would).
"""

from __future__ import annotations

from sitl.autopilot.modes.base import FlightMode, ModeOutput
from sitl.autopilot.modes.numbers import Mode
from stwind_companion import frames
from stwind_companion.control import VehicleState


class ModeStabilize(FlightMode):
    number = Mode.STABILIZE

    def init(self, state: VehicleState) -> None:
        self.fw.reset_altitude_target()

    def run(self, state: VehicleState, dt: float) -> ModeOutput:
        q = frames.quaternion_from_euler(0.0, 0.0, self.fw.yaw_hold)
        return ModeOutput(q, (0.0, 0.0, 0.0), self.fw.params.hover_throttle_reported, 0.0, True)
