"""GUIDED's sub-modes (``ModeGuided::SubMode`` in ArduCopter/mode_guided.cpp).

One class each: the zero-velocity hold of ``init(true)``, the take-off, the position /
position-velocity-acceleration / velocity-acceleration / acceleration targets of
SET_POSITION_TARGET_LOCAL_NED, and the angle control of SET_ATTITUDE_TARGET. A sub-mode
moves the shared shaped target ``fw.target`` (m, m/s, m/s^2 NED) and flies it, or flies
the attitude target; :class:`~sitl.autopilot.modes.guided.ModeGuided` holds the current
one and replaces it when a new target arrives.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from sitl.autopilot.modes.base import ARRIVED_M, ModeOutput, level
from stwind_companion import frames
from stwind_companion.control import VehicleState
from stwind_companion.control.types import Vec3

if TYPE_CHECKING:
    from sitl.autopilot.modes.guided import ModeGuided
    from sitl.autopilot.params import AutopilotParameters

TAKEOFF_SLEW_S = 2.0
"""TKOFF_SLEW_TIME: on the ground a take-off raises the throttle from 0 to 1 in this time
until the vehicle leaves the ground (``_AutoTakeoff::run`` in ArduCopter/takeoff.cpp)."""
TAKEOFF_THROTTLE_MAX = 0.9
"""TKOFF_THR_MAX: a take-off throttle this high counts as airborne."""
ZERO: Vec3 = (0.0, 0.0, 0.0)


class Submode:
    """One GUIDED sub-mode: ``run`` is ModeGuided's run while it is current."""

    taking_off = False
    """EXTENDED_SYS_STATE TAKEOFF, and the motors spool up though still landed."""
    continues_target = False
    """A new position target goes on from the shaped target where it is (it restarts at
    the vehicle after a hold, a take-off or attitude control)."""

    def run(self, guided: ModeGuided, state: VehicleState, dt: float) -> ModeOutput:
        raise NotImplementedError

    def demand_takeoff(self, guided: ModeGuided) -> bool:
        """On the ground, armed: does this sub-mode ask to leave it?"""
        return False


class Hold(Submode):
    """``init(true)``: brake the target to a stop and hold it (also after a rejected target)."""

    def run(self, guided: ModeGuided, state: VehicleState, dt: float) -> ModeOutput:
        p = guided.fw.params
        guided.fw.target.move_at(ZERO, p.wpnav_accel_m_s2, p.wpnav_accel_z_m_s2, dt)
        return guided.fly_held_target(state, dt)


class AngleControl(Submode):
    """``ModeGuided::angle_control_run``: the last attitude target (``guided.angle``)
    until GUID_TIMEOUT, then level at its heading with a climb rate of 0 (the
    thrust-as-throttle demand is dropped). SET_ATTITUDE_TARGET is flown with no tilt
    limit: the companion has to limit it."""

    def run(self, guided: ModeGuided, state: VehicleState, dt: float) -> ModeOutput:
        fw = guided.fw
        a = guided.angle
        if guided.angle_timed_out():
            yaw = frames.euler_from_quaternion(a.quaternion)[2] if a is not None else fw.yaw_hold
            return guided.fly_level_climb(state, yaw, 0.0, dt)
        rates = a.target.body_rates
        if a.target.quaternion is None and rates is not None:
            a.quaternion = integrate_body_rates(a.quaternion, rates, dt)
        q = a.quaternion
        if a.target.use_thrust:
            roll, pitch, _ = frames.euler_from_quaternion(q)
            # No altitude loop: on timeout it restarts from here, with no stale integrators.
            fw.reset_altitude_target()
            fw.pid.reset()
            return ModeOutput(q, rates or ZERO, a.target.thrust, frames.tilt_angle(roll, pitch), True)
        return guided.fly_attitude_climb(state, q, rates, a.target.climb_rate_m_s, dt)

    def demand_takeoff(self, guided: ModeGuided) -> bool:
        """A live attitude target with positive thrust or climb rate takes off."""
        if guided.angle is None or guided.angle_timed_out():
            return False
        target = guided.angle.target
        if (target.use_thrust and target.thrust > 0.0) or (not target.use_thrust and target.climb_rate_m_s > 0.0):
            guided.fw.take_off()
            return True
        return False


class _Targeted(Submode):
    """A sub-mode with an input target: goal (m NED, or None), velocity (m/s),
    acceleration (m/s^2), yaw rate (rad/s) and the boot time (s) it was received at;
    past GUID_TIMEOUT the velocity and acceleration inputs drop to zero."""

    continues_target = True

    def __init__(
        self, goal_ned: Vec3 | None, velocity_ned: Vec3, acceleration_ned: Vec3, yaw_rate: float, update_time_s: float
    ):
        self.goal_ned = goal_ned
        self.velocity_ned = velocity_ned
        self.acceleration_ned = acceleration_ned
        self.yaw_rate = yaw_rate
        self.update_time_s = update_time_s

    def shape(self, guided: ModeGuided, state: VehicleState, dt: float, timed_out: bool) -> None:
        """Move the shaped target one step toward this input."""
        raise NotImplementedError

    def run(self, guided: ModeGuided, state: VehicleState, dt: float) -> ModeOutput:
        fw = guided.fw
        timed_out = fw.time_boot_s - self.update_time_s > fw.params.guid_timeout_s
        self.shape(guided, state, dt, timed_out)
        if self.yaw_rate and not timed_out:
            fw.yaw_hold = frames.wrap_pi(fw.yaw_hold + self.yaw_rate * dt)
        return guided.fly_held_target(state, dt)


class Position(_Targeted):
    """``pos_control_run``: shaped to the goal at WPNAV_SPEED / WPNAV_ACCEL."""

    def shape(self, guided: ModeGuided, state: VehicleState, dt: float, timed_out: bool) -> None:
        guided.move_toward(self.goal_ned, dt)


class Takeoff(_Targeted):
    """``ModeGuided::takeoff_run`` to ``goal_ned``: on the ground the throttle ramp of
    :meth:`from_ground`, then the shaped climb; on arrival a position hold there."""

    taking_off = True
    continues_target = False

    def __init__(self, goal_ned: Vec3, update_time_s: float):
        super().__init__(goal_ned, ZERO, ZERO, 0.0, update_time_s)
        self.throttle = 0.0

    def demand_takeoff(self, guided: ModeGuided) -> bool:
        return True

    def run(self, guided: ModeGuided, state: VehicleState, dt: float) -> ModeOutput:
        if guided.fw.land_complete:
            return self.from_ground(guided, state, dt)
        return super().run(guided, state, dt)

    def shape(self, guided: ModeGuided, state: VehicleState, dt: float, timed_out: bool) -> None:
        fw = guided.fw
        goal = self.goal_ned
        guided.move_toward(goal, dt)
        if abs(state.position_ned[2] - goal[2]) < ARRIVED_M and abs(fw.target.position[2] - goal[2]) < 0.01:
            guided.submode = Position(goal, ZERO, ZERO, 0.0, fw.time_boot_s)

    def from_ground(self, guided: ModeGuided, state: VehicleState, dt: float) -> ModeOutput:
        """``_AutoTakeoff::run`` while landed: once spooled up, the throttle rises at
        1/TKOFF_SLEW_TIME until the vehicle climbs at 10 % of WPNAV_SPEED_UP, accelerates
        upward at half WPNAV_ACCEL_Z or the throttle reaches TKOFF_THR_MAX; then the
        altitude target starts from the vehicle's own height and climb rate."""
        fw = guided.fw
        p = fw.params
        if fw.spool >= 1.0:
            self.throttle = min(1.0, self.throttle + dt / TAKEOFF_SLEW_S)
        climbing = (
            -state.velocity_ned[2] >= 0.1 * p.wpnav_speed_up_m_s
            or -fw.land_detector.accel_filt[2] >= 0.5 * p.wpnav_accel_z_m_s2
        )
        if climbing or self.throttle >= TAKEOFF_THROTTLE_MAX:
            fw.take_off()
        return ModeOutput(level(state), ZERO, self.throttle, 0.0, True)


class PosVelAccel(_Targeted):
    """``posvelaccel_control_run``: the input moves on with its own velocity and
    acceleration between updates (``input_pos_vel_accel_NE`` / ``_U``) and the target is
    shaped onto it; past GUID_TIMEOUT it stops where it is."""

    def shape(self, guided: ModeGuided, state: VehicleState, dt: float, timed_out: bool) -> None:
        fw = guided.fw
        p = fw.params
        if timed_out:
            self.velocity_ned = self.acceleration_ned = ZERO
            fw.target.velocity = [0.0, 0.0, 0.0]
            fw.target.acceleration = [0.0, 0.0, 0.0]
        else:
            a_in, v_in = self.acceleration_ned, self.velocity_ned
            self.goal_ned = tuple(self.goal_ned[i] + v_in[i] * dt + 0.5 * a_in[i] * dt * dt for i in range(3))
            self.velocity_ned = tuple(v_in[i] + a_in[i] * dt for i in range(3))
        fw.target.follow(
            self.goal_ned,
            self.velocity_ned,
            self.acceleration_ned,
            p.wpnav_speed_m_s,
            p.wpnav_accel_m_s2,
            p.wpnav_speed_up_m_s,
            p.wpnav_speed_dn_m_s,
            p.wpnav_accel_z_m_s2,
            dt,
        )


class VelAccel(_Targeted):
    """``velaccel_control_run``: the target's velocity shaped to the input's (limited
    to WPNAV_SPEED / _UP / _DN); past GUID_TIMEOUT to zero, and the yaw rate stops."""

    def advance_input(self, dt: float) -> None:
        """The input between updates: a velocity target stays as it is."""

    def shape(self, guided: ModeGuided, state: VehicleState, dt: float, timed_out: bool) -> None:
        p = guided.fw.params
        if timed_out:
            self.velocity_ned = self.acceleration_ned = ZERO
            self.yaw_rate = 0.0
        else:
            self.advance_input(dt)
        guided.fw.target.move_at(limit_velocity(self.velocity_ned, p), p.wpnav_accel_m_s2, p.wpnav_accel_z_m_s2, dt)


class Accel(VelAccel):
    """``accel_control_run``: an acceleration-only target integrates into the velocity
    input between updates."""

    def advance_input(self, dt: float) -> None:
        self.velocity_ned = tuple(self.velocity_ned[i] + self.acceleration_ned[i] * dt for i in range(3))


TARGET_SUBMODES: dict[str, type[_Targeted]] = {
    "pos": Position,
    "posvelaccel": PosVelAccel,
    "velaccel": VelAccel,
    "accel": Accel,
}
"""The sub-mode for :attr:`sitl.autopilot.guided.PositionTarget.kind`."""


def integrate_body_rates(q, rates: Vec3, dt: float) -> tuple[float, float, float, float]:
    """q <- q * exp(w dt / 2): the target attitude advanced by body rates (FRD)."""
    wx, wy, wz = rates
    angle = math.sqrt(wx * wx + wy * wy + wz * wz) * dt
    if angle < 1e-12:
        return tuple(q)
    s = math.sin(0.5 * angle) / (angle / dt)
    dq = (math.cos(0.5 * angle), wx * s, wy * s, wz * s)
    out = frames.quaternion_multiply(q, dq)
    n = frames.quaternion_norm(out)
    return tuple(c / n for c in out)


def limit_velocity(v: Vec3, p: AutopilotParameters) -> Vec3:
    """A velocity input within WPNAV_SPEED horizontally, WPNAV_SPEED_UP / _DN vertically."""
    vx, vy, vz = v
    h = math.hypot(vx, vy)
    if h > p.wpnav_speed_m_s:
        vx, vy = vx * p.wpnav_speed_m_s / h, vy * p.wpnav_speed_m_s / h
    return (vx, vy, min(p.wpnav_speed_dn_m_s, max(-p.wpnav_speed_up_m_s, vz)))
