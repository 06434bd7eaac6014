"""RTL (ArduCopter/mode_rtl.cpp): climb to RTL_ALT, fly home at WPNAV_SPEED, land.

The phases are ModeRTL's sub-modes INITIAL_CLIMB, RETURN_HOME and LAND (no loiter at
home, no final descent: RTL_LOIT_TIME 0, RTL_ALT_FINAL 0); each leg is a shaped target
that has to come to rest on its destination before the next one starts.
"""

from __future__ import annotations

import enum
import math

from sitl.autopilot.modes.base import (
    ARRIVED_M,
    ARRIVED_SPEED_M_S,
    FlightMode,
    ModeOutput,
)
from sitl.autopilot.modes.land import LandDescent
from sitl.autopilot.modes.numbers import Mode
from stwind_companion.control import VehicleState


class RtlPhase(enum.Enum):
    """``ModeRTL::SubMode``, as far as the fake flies it."""

    CLIMB = enum.auto()
    RETURN = enum.auto()
    LAND = enum.auto()


class ModeRTL(FlightMode):
    number = Mode.RTL
    requires_position = True
    allows_arming = False
    uses_position_controller = True
    requires_home = True

    def init(self, state: VehicleState) -> None:
        self.phase = RtlPhase.CLIMB
        self.return_z = 0.0
        self.descent: LandDescent | None = None
        self.fw.target_on(state, moving=True)

    @property
    def landing(self) -> bool:
        return self.phase is RtlPhase.LAND

    def run(self, state: VehicleState, dt: float) -> ModeOutput:
        fw = self.fw
        target = fw.target
        home = fw.home_ned or (state.position_ned[0], state.position_ned[1], 0.0)
        rtl_z = min(home[2] - fw.params.rtl_alt_m, target.position[2])
        if self.phase is RtlPhase.CLIMB:
            self.move_toward((target.position[0], target.position[1], rtl_z), dt)
            if abs(target.position[2] - rtl_z) < 0.01 and abs(state.position_ned[2] - rtl_z) < 5 * ARRIVED_M:
                self.phase = RtlPhase.RETURN
                self.return_z = rtl_z
        if self.phase is RtlPhase.RETURN:
            goal = (home[0], home[1], self.return_z)
            self.move_toward(goal, dt)
            # wp_nav->reached_wp_destination: the target has come to rest on home (the
            # shaped target passes through it at speed first, then settles back).
            stopped = math.hypot(*target.velocity[:2]) < ARRIVED_SPEED_M_S
            if (
                math.dist(target.position, goal) < 0.01
                and stopped
                and math.dist(state.position_ned[:2], goal[:2]) < 5 * ARRIVED_M
            ):
                self.phase = RtlPhase.LAND
                self.descent = LandDescent(self, control_position=True)
                # ModeRTL::land_start: loiter_nav->init_target(wp destination), at rest.
                target.set_state(goal, (0.0, 0.0, target.velocity[2]))
        if self.descent is not None:
            return self.descent.run(state, dt)
        return self.fly_held_target(state, dt)
