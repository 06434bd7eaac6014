"""LOITER (ArduCopter/mode_loiter.cpp) with the pilot's sticks centred: stop at the
stopping point and hold it, braking at WPNAV_ACCEL."""

from __future__ import annotations

from sitl.autopilot.modes.base import FlightMode, ModeOutput
from sitl.autopilot.modes.numbers import Mode
from stwind_companion.control import VehicleState


class ModeLoiter(FlightMode):
    number = Mode.LOITER
    requires_position = True
    uses_position_controller = True

    def init(self, state: VehicleState) -> None:
        self.fw.target_on(state, moving=True)

    def decel_m_s2(self) -> float:
        """How hard the target brakes to its stop (m/s^2)."""
        return self.fw.params.wpnav_accel_m_s2

    def run(self, state: VehicleState, dt: float) -> ModeOutput:
        self.fw.target.move_at((0.0, 0.0, 0.0), self.decel_m_s2(), self.fw.params.wpnav_accel_z_m_s2, dt)
        return self.fly_held_target(state, dt)
