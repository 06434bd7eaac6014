"""GUIDED and GUIDED_NOGPS (ArduCopter/mode_guided.cpp, mode_guided_nogps.cpp).

GUIDED: take-off (MAV_CMD_NAV_TAKEOFF), position / velocity / acceleration targets
(SET_POSITION_TARGET_LOCAL_NED), attitude targets (SET_ATTITUDE_TARGET), and a hold after
a rejected target; each is a sub-mode (``sitl/autopilot/modes/guided_submodes.py``).
GUIDED_NOGPS flies attitude targets only (level, climb rate 0 until the first one). How
the messages are read is ``sitl/autopilot/guided.py``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot import guided as messages
from sitl.autopilot.modes.base import FlightMode, ModeOutput, Quaternion
from sitl.autopilot.modes.guided_submodes import (
    TARGET_SUBMODES,
    ZERO,
    AngleControl,
    Hold,
    Submode,
    Takeoff,
)
from sitl.autopilot.modes.numbers import Mode
from stwind_companion.control import VehicleState
from stwind_companion.control.types import Vec3

logger = logging.getLogger(__name__)


@dataclass
class AngleState:
    """``guided_angle_state``: the last accepted attitude target, the attitude it is at
    (advanced by its body rates when it gives no attitude) and its boot time (s)."""

    target: messages.AttitudeTarget
    quaternion: Quaternion
    update_time_s: float


class ModeGuided(FlightMode):
    number = Mode.GUIDED
    requires_position = True
    uses_position_controller = True
    is_guided = True
    has_user_takeoff = True

    def init(self, state: VehicleState) -> None:
        self.hold(state)

    def hold(self, state: VehicleState) -> None:
        """``init(true)``: the zero-velocity hold from where the vehicle is, moving."""
        self.submode: Submode = Hold()
        self.angle: AngleState | None = None
        self.fw.target_on(state, moving=True)

    @property
    def taking_off(self) -> bool:
        return self.submode.taking_off

    def demand_takeoff(self) -> bool:
        return self.submode.demand_takeoff(self)

    def run(self, state: VehicleState, dt: float) -> ModeOutput:
        return self.submode.run(self, state, dt)

    def angle_timed_out(self) -> bool:
        """No attitude target, or none for GUID_TIMEOUT."""
        return self.angle is None or self.fw.time_boot_s - self.angle.update_time_s > self.fw.params.guid_timeout_s

    # --- targets and commands -----------------------------------------------------------

    def do_user_takeoff_start(self, goal_ned: Vec3, state: VehicleState) -> int:
        self.fw.target_on(state)
        self.submode = Takeoff(goal_ned, self.fw.time_boot_s)
        logger.info("t=%.2f takeoff to %.2f m NED", self.fw.time_boot_s, goal_ned[2])
        return mavlink.MAV_RESULT_ACCEPTED

    def attitude_target(self, type_mask: int, q, body_rates: Vec3, thrust: float) -> None:
        fw = self.fw
        p = fw.params
        decoded = messages.decode_attitude_target(
            type_mask, q, body_rates, thrust, p.thrust_as_thrust, p.wpnav_speed_up_m_s, p.wpnav_speed_dn_m_s
        )
        if isinstance(decoded, messages.Rejected):
            self.reject(decoded.reason)
            return
        quaternion = decoded.quaternion
        if quaternion is None:  # ATTITUDE_IGNORE: integrate the body rates from the current target
            quaternion = self.angle.quaternion if self.angle is not None else fw.flown.quaternion
        first = self.angle is None or not isinstance(self.submode, AngleControl)
        self.angle = AngleState(decoded, quaternion, fw.time_boot_s)
        self.submode = AngleControl()
        if first:
            fw.reset_altitude_target()

    def position_target(
        self, type_mask: int, frame: int, position, velocity, acceleration, yaw: float, yaw_rate: float
    ) -> None:
        fw = self.fw
        state = fw.estimate()
        decoded = messages.decode_position_target(
            type_mask, frame, position, velocity, acceleration, yaw, yaw_rate, state.position_ned, state.yaw
        )
        if isinstance(decoded, messages.Rejected):
            self.reject(decoded.reason)
            return
        if not self.submode.continues_target:
            fw.target_on(state, moving=True)
        if decoded.yaw is not None:
            fw.yaw_hold = decoded.yaw
        self.submode = TARGET_SUBMODES[decoded.kind](
            decoded.position_ned,
            decoded.velocity_ned or ZERO,
            decoded.acceleration_ned or ZERO,
            decoded.yaw_rate or 0.0,
            fw.time_boot_s,
        )

    def reject(self, reason: str) -> None:
        """A malformed target stops the vehicle and holds (``mode_guided.init(true)``)."""
        self.fw.target_rejected(reason)
        self.hold(self.fw.estimate())


class ModeGuidedNoGps(ModeGuided):
    """GUIDED_NOGPS: only the angle controller, no position targets, no take-off run."""

    number = Mode.GUIDED_NOGPS
    requires_position = False
    uses_position_controller = False

    def init(self, state: VehicleState) -> None:
        self.angle_control()

    def angle_control(self) -> None:
        """``angle_control_start``: level, climb rate 0 from the vehicle's height."""
        self.submode = AngleControl()
        self.angle = None
        self.fw.reset_altitude_target()

    def do_user_takeoff_start(self, goal_ned: Vec3, state: VehicleState) -> int:
        # Accepted, but GUIDED_NOGPS only runs the angle controller: climbing is up to
        # the attitude targets' thrust (mode_guided_nogps.cpp).
        return mavlink.MAV_RESULT_ACCEPTED

    def position_target(
        self, type_mask: int, frame: int, position, velocity, acceleration, yaw: float, yaw_rate: float
    ) -> None:
        """Ignored: GUIDED_NOGPS has no position controller."""

    def reject(self, reason: str) -> None:
        self.fw.target_rejected(reason)
        self.angle_control()
