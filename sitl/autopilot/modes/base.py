"""The flight-mode extension point of the fake firmware (ArduCopter/mode.h ``class Mode``).

A mode is one class with ArduCopter's life cycle: ``init`` when it is entered (the
firmware has already checked that it may be), ``run`` once per main-loop period while it
is the current mode and the vehicle is armed and flying (or asking to leave the ground,
:meth:`FlightMode.demand_takeoff`), ``exit`` when another mode replaces it. A new
instance is made on every entry, so a mode's own fields are its state for that stay and
nothing carries over.

What a mode shares with the others lives on the firmware, as the ``copter`` singletons do
in ArduCopter: the shaped target ``fw.target`` (AC_PosControl's target, m, m/s, m/s^2
NED), the position controller ``fw.pid``, the heading held ``fw.yaw_hold`` (rad), the
parameters ``fw.params`` and ``fw.land_detector``. A mode reads the EKF's
:class:`~stwind_companion.control.types.VehicleState` it is handed (NED / FRD, SI) and
returns a :class:`ModeOutput`: the attitude target and throttle the firmware hands the
plant after the angle boost, the spool-up limit and the land detector.

To add a mode: subclass :class:`FlightMode` in ``sitl/autopilot/modes/<name>.py``, give
it its ``number`` (:class:`~sitl.autopilot.modes.numbers.Mode`) and the properties below,
and list it in ``sitl/autopilot/modes/__init__.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot.modes.numbers import Mode
from stwind_companion import frames
from stwind_companion.control import Reference, VehicleState
from stwind_companion.control.types import MIN_THRUST_COSINE, Vec3

if TYPE_CHECKING:
    from sitl.autopilot.firmware import Firmware

ARRIVED_M = 0.1
"""A shaped leg (take-off, RTL climb / return) is complete within this distance."""
ARRIVED_SPEED_M_S = 0.05
"""... and with the shaped target slower than this (at rest on the destination)."""
HOVER_LEARN_VZ_ZERO_M_S = 1e-3
"""``Copter::update_throttle_hover`` learns only while the position controller's desired
climb rate is zero; the shaped target's settles to within this (m/s)."""

Quaternion = tuple[float, float, float, float]


@dataclass(frozen=True)
class ModeOutput:
    """What a mode's ``run`` asks for in one loop.

    ``quaternion`` is the attitude target (w, x, y, z, NED -> FRD), ``body_rates`` the
    rate feed-forward (rad/s, FRD), ``throttle`` ArduCopter's throttle_in (0..1 of the
    true maximum thrust) before the angle boost, ``tilt_rad`` the target's tilt (the
    boost and the land detector use it), ``angle_boost`` whether
    ``set_throttle_out(..., apply_angle_boost=true)`` applies. ``position_controlled``:
    AC_PosControl flew this loop (HEARTBEAT GUIDED_ENABLED, POSITION_TARGET_LOCAL_NED);
    ``hover_learnable``: its desired climb rate is zero (MOT_THST_HOVER may learn).
    """

    quaternion: Quaternion
    body_rates: Vec3
    throttle: float
    tilt_rad: float
    angle_boost: bool
    position_controlled: bool = False
    hover_learnable: bool = False


class FlightMode:
    """One ArduCopter flight mode (see the module docstring for the contract).

    The class properties are ArduCopter's ``Mode`` virtuals: ``requires_position``
    (``requires_GPS()``: needs an EKF position to be entered while armed, or to arm),
    ``allows_arming`` (from a ground station), ``uses_position_controller`` (its run()
    keeps AC_PosControl's NE controller initialised even on the ground: HEARTBEAT
    GUIDED_ENABLED, observed disarmed in GUIDED and LAND), ``is_guided``
    (``in_guided_mode()``: accepts SET_ATTITUDE_TARGET), ``has_user_takeoff``
    (accepts MAV_CMD_NAV_TAKEOFF) and ``requires_home`` (cannot be entered armed before
    home is set: ``ModeRTL::init``).
    """

    number: ClassVar[Mode]
    requires_position: ClassVar[bool] = False
    allows_arming: ClassVar[bool] = True
    uses_position_controller: ClassVar[bool] = False
    is_guided: ClassVar[bool] = False
    has_user_takeoff: ClassVar[bool] = False
    requires_home: ClassVar[bool] = False

    def __init__(self, fw: Firmware):
        self.fw = fw

    # --- life cycle -------------------------------------------------------------------

    def init(self, state: VehicleState) -> None:
        """Entered: restart the targets this mode flies from ``state``."""

    def run(self, state: VehicleState, dt: float) -> ModeOutput:
        """One main-loop period of ``dt`` s while armed and flying."""
        raise NotImplementedError

    def exit(self) -> None:
        """Left for another mode."""

    # --- what the firmware asks of the current mode -------------------------------------

    @property
    def taking_off(self) -> bool:
        """A take-off is under way (EXTENDED_SYS_STATE TAKEOFF; spools up on the ground)."""
        return False

    @property
    def landing(self) -> bool:
        """The mode is landing (EXTENDED_SYS_STATE LANDING; disarms once landed)."""
        return False

    def demand_takeoff(self) -> bool:
        """On the ground, armed: does the mode ask to leave it (take-off, positive demand)?"""
        return False

    def do_user_takeoff_start(self, goal_ned: Vec3, state: VehicleState) -> int:
        """MAV_CMD_NAV_TAKEOFF to ``goal_ned``, already checked (``Mode::do_user_takeoff``)."""
        return mavlink.MAV_RESULT_FAILED

    def attitude_target(self, type_mask: int, q, body_rates: Vec3, thrust: float) -> None:
        """SET_ATTITUDE_TARGET: ignored outside the guided modes."""

    def position_target(
        self, type_mask: int, frame: int, position, velocity, acceleration, yaw: float, yaw_rate: float
    ) -> None:
        """SET_POSITION_TARGET_LOCAL_NED: ignored outside GUIDED."""

    # --- helpers the modes fly with (ArduCopter's Mode and AC_PosControl) ---------------

    def ground_idle(self, state: VehicleState) -> ModeOutput:
        """``make_safe_ground_handling``: motors at idle, targets follow the vehicle."""
        fw = self.fw
        fw.target_on(state)
        fw.pid.reset()
        if not fw.armed:
            fw.yaw_hold = state.yaw
        return ModeOutput(level(state), (0.0, 0.0, 0.0), 0.0, 0.0, False)

    def fly_position(self, state: VehicleState, ref: Reference, dt: float, xy_limited: bool = False) -> ModeOutput:
        """AC_PosControl: pid -> lean angles (<= ANGLE_MAX) and boosted throttle."""
        fw = self.fw
        learnable = abs(fw.target.velocity[2]) < HOVER_LEARN_VZ_ZERO_M_S
        cmd = fw.pid.update(state, ref, dt, xy_limited)
        q = frames.quaternion_from_euler(cmd.roll, cmd.pitch, cmd.yaw)
        return ModeOutput(
            q, (0.0, 0.0, 0.0), self.vertical_throttle(cmd.thrust_n, state), cmd.tilt, True, True, learnable
        )

    def fly_held_target(self, state: VehicleState, dt: float, xy_limited: bool = False) -> ModeOutput:
        """:meth:`fly_position` on the shaped target at the held heading."""
        return self.fly_position(state, self.fw.target.reference(self.fw.yaw_hold), dt, xy_limited)

    def fly_attitude_climb(
        self, state: VehicleState, q: Quaternion, rates: Vec3 | None, climb_rate_m_s: float, dt: float
    ) -> ModeOutput:
        """Attitude from the caller, thrust from the pid's altitude loop at a climb rate (m/s, up)."""
        fw = self.fw
        p = fw.params
        vz = min(p.wpnav_speed_dn_m_s, max(-p.wpnav_speed_up_m_s, -climb_rate_m_s))
        fw.target.move_at((0.0, 0.0, vz), 1.0, p.wpnav_accel_z_m_s2, dt)
        x, y, _ = state.position_ned
        vx, vy, _ = state.velocity_ned
        # Horizontal target on the vehicle: only the pid's vertical output is used.
        target = fw.target
        ref = Reference(
            (x, y, target.position[2]), (vx, vy, target.velocity[2]), (0.0, 0.0, target.acceleration[2]), state.yaw
        )
        learnable = abs(target.velocity[2]) < HOVER_LEARN_VZ_ZERO_M_S
        cmd = fw.pid.update(state, ref, dt)
        roll, pitch, _ = frames.euler_from_quaternion(q)
        return ModeOutput(
            q,
            rates or (0.0, 0.0, 0.0),
            self.vertical_throttle(cmd.thrust_n, state),
            frames.tilt_angle(roll, pitch),
            True,
            False,
            learnable,
        )

    def fly_level_climb(self, state: VehicleState, yaw: float, climb_rate_m_s: float, dt: float) -> ModeOutput:
        """:meth:`fly_attitude_climb` level at heading ``yaw`` (rad)."""
        return self.fly_attitude_climb(state, frames.quaternion_from_euler(0.0, 0.0, yaw), None, climb_rate_m_s, dt)

    def move_toward(self, goal: Vec3, dt: float) -> None:
        """One shaped step toward ``goal`` with the WPNAV_* speed and acceleration limits."""
        p = self.fw.params
        self.fw.target.move_toward(
            goal,
            p.wpnav_speed_m_s,
            p.wpnav_accel_m_s2,
            p.wpnav_speed_up_m_s,
            p.wpnav_speed_dn_m_s,
            p.wpnav_accel_z_m_s2,
            dt,
        )

    def vertical_throttle(self, thrust_n: float, state: VehicleState) -> float:
        """The pid's thrust (N, with 1/cos of the measured tilt) -> ArduCopter's throttle_in."""
        cc = max(MIN_THRUST_COSINE, math.cos(state.roll) * math.cos(state.pitch))
        return thrust_n * cc / self.fw.plant.max_thrust_n


def level(state: VehicleState) -> Quaternion:
    """Level at the vehicle's own heading."""
    return frames.quaternion_from_euler(0.0, 0.0, state.yaw)
