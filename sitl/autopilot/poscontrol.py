"""The fake firmware's own position controller: ArduCopter's AC_PosControl.

The cascade per axis is the project's :class:`~stwind_companion.control.laws.PidAxis`
(position P -> velocity PID with feed-forward, PSC_* gains from ``autopilot.psc``, the
same as the real SITL reports: PSC_POSXY_P 1, PSC_VELXY_P 2 / I 1 / D 0.25, FLTE / FLTD
5 Hz), with the horizontal velocity error low-passed before it (AC_PID_2D's FLTE). What
is ArduCopter's own here too is how the horizontal acceleration demand becomes an attitude
(``AC_PosControl::accel_NE_to_lean_angles``): the demand is limited to
g tan(ANGLE_MAX) and the lean is atan(a / g) in the vehicle's forward / right axes,
independent of the thrust being flown. The companion's controllers instead tilt the
thrust axis by m a / T; the two agree only where the thrust balances the weight. They
part on the ground: the altitude loop winds the thrust down after touchdown while the
velocity integrator still holds the wind it held in flight, so m a / T would lean
further and further, whereas ArduCopter keeps leaning what it leaned in the air (what
its land detector checks against 15 deg, ``ArduCopter/land_detector.cpp``).

The thrust is m (g - a_z) / (cos phi cos theta) of the measured attitude, clamped to
``autopilot.psc``'s fractions of the plant's max thrust (the throttle range); the integrators do not grow into a limit (``AC_PosControl``'s
``_limit_vector``).
"""

from __future__ import annotations

import math

from stwind_companion.control.laws import PidAxis
from stwind_companion.control.types import MIN_THRUST_COSINE, AttitudeThrustCommand, Reference, VehicleState
from stwind_companion.frames import GRAVITY_M_S2


def accel_to_lean_angles(a_north: float, a_east: float, yaw: float) -> tuple[float, float]:
    """``AC_PosControl::accel_NE_to_lean_angles``: (roll, pitch) rad for a horizontal
    acceleration (m/s^2, NED) at heading ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    forward, right = a_north * c + a_east * s, -a_north * s + a_east * c
    pitch = math.atan(-forward / GRAVITY_M_S2)
    return math.atan(right * math.cos(pitch) / GRAVITY_M_S2), pitch


def lean_angles_to_accel(roll: float, pitch: float, yaw: float) -> tuple[float, float]:
    """``AC_PosControl::lean_angles_to_accel_xy``: the horizontal acceleration (m/s^2,
    NED) an attitude holds at constant altitude."""
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    sy, cy = math.sin(yaw), math.cos(yaw)
    k = GRAVITY_M_S2 / max(cr * cp, 0.1)
    return k * (-cy * sp * cr - sy * sr), k * (-sy * sp * cr + cy * sr)


class PositionController:
    """AC_PosControl: position/velocity targets -> lean angles and collective thrust."""

    def __init__(self, config, angle_max_deg: float):
        p = config.autopilot.psc
        self.mass_kg = config.vehicle.mass_kg
        self.thrust_min_n = p.thrust_min_fraction * config.vehicle.max_thrust_n
        self.thrust_max_n = p.thrust_max_fraction * config.vehicle.max_thrust_n
        self.angle_max_rad = math.radians(angle_max_deg)
        self.accel_max_m_s2 = GRAVITY_M_S2 * math.tan(self.angle_max_rad)
        self.x_law = PidAxis(p.pos_xy_p, p.vel_xy_p, p.vel_xy_i, p.vel_xy_d, p.vel_xy_imax_m_s2, p.vel_xy_filter_hz)
        self.y_law = PidAxis(p.pos_xy_p, p.vel_xy_p, p.vel_xy_i, p.vel_xy_d, p.vel_xy_imax_m_s2, p.vel_xy_filter_hz)
        self.z_law = PidAxis(p.pos_z_p, p.vel_z_p, p.vel_z_i, 0.0, p.vel_z_imax_m_s2, p.vel_xy_filter_hz)
        self.error_filter_hz = p.vel_xy_filter_hz
        self._error_ne: list[float] | None = None

    def reset(self) -> None:
        """Forget the integrators (a mode change or a restart on the ground)."""
        for law in (self.x_law, self.y_law, self.z_law):
            law.reset()
        self._error_ne = None

    def _filtered_error_ne(self, errors: tuple[float, float], dt: float) -> tuple[float, float]:
        """``AC_PID_2D::update_all``: the velocity error itself is low-passed (PSC_NE_VEL_FLTE)
        before P, I and D act on it; the filter restarts at the raw error after a reset."""
        if self._error_ne is None or dt <= 0.0:
            self._error_ne = list(errors)
        else:
            alpha = 1.0 - math.exp(-2.0 * math.pi * self.error_filter_hz * dt)
            for i in range(2):
                self._error_ne[i] += alpha * (errors[i] - self._error_ne[i])
        return self._error_ne[0], self._error_ne[1]

    def init_xy(self, roll: float, pitch: float, yaw: float, accel_desired_ne=(0.0, 0.0)) -> None:
        """``AC_PosControl::init_NE_controller``: the velocity integrators restart at the
        acceleration the attitude target leans for (``lean_angles_to_accel_xy``) less
        the feed-forward ``accel_desired_ne`` the target starts with."""
        self.x_law.reset()
        self.y_law.reset()
        a_x, a_y = lean_angles_to_accel(roll, pitch, yaw)
        for law, a, ff in ((self.x_law, a_x, accel_desired_ne[0]), (self.y_law, a_y, accel_desired_ne[1])):
            law.integral = min(law.imax, max(-law.imax, a - ff))

    def update(self, state: VehicleState, ref: Reference, dt: float, xy_limited: bool = False) -> AttitudeThrustCommand:
        """One loop: the attitude target and thrust (N) for ``ref`` from ``state``;
        ``xy_limited`` holds the horizontal integrators (``set_externally_limited_NE``)."""
        px, py, pz = state.position_ned
        vx, vy, vz = state.velocity_ned
        rx, ry, rz = ref.position_ned
        rvx, rvy, rvz = ref.velocity_ned
        rax, ray, raz = ref.acceleration_ned
        a_z = self.z_law.command(pz - rz, vz - rvz, raz, 0.0)
        cc = max(MIN_THRUST_COSINE, math.cos(state.roll) * math.cos(state.pitch))
        thrust_raw = self.mass_kg * (GRAVITY_M_S2 - a_z) / cc
        thrust = min(self.thrust_max_n, max(self.thrust_min_n, thrust_raw))
        # the laws' error is v_target - v = -e_v - pos_p e_p: hand them the filtered one
        ep_x, ep_y = px - rx, py - ry
        err_x, err_y = self._filtered_error_ne(
            (-(vx - rvx) - self.x_law.pos_p * ep_x, -(vy - rvy) - self.y_law.pos_p * ep_y), dt
        )
        a_x = self.x_law.command(ep_x, -err_x - self.x_law.pos_p * ep_x, rax, 0.0)
        a_y = self.y_law.command(ep_y, -err_y - self.y_law.pos_p * ep_y, ray, 0.0)
        norm = math.hypot(a_x, a_y)
        # the integrators' step, held along the limit where the demand is limited
        # (AC_PID_2D::update_i: it may still grow perpendicular to it)
        di_x, di_y = self.x_law.vel_i * self.x_law.sigma * dt, self.y_law.vel_i * self.y_law.sigma * dt
        if norm > self.accel_max_m_s2:
            l_x, l_y = a_x / norm, a_y / norm
            a_x, a_y = l_x * self.accel_max_m_s2, l_y * self.accel_max_m_s2
            outward = di_x * l_x + di_y * l_y
            if outward > 0.0:
                di_x, di_y = di_x - l_x * outward, di_y - l_y * outward
        roll, pitch = accel_to_lean_angles(a_x, a_y, ref.yaw)
        for law, di in ((self.x_law, di_x), (self.y_law, di_y)):
            law.advance(dt, True)
            if not xy_limited and dt > 0.0:
                law.integral = min(law.imax, max(-law.imax, law.integral + di))
        self.z_law.advance(dt, thrust != thrust_raw)
        return AttitudeThrustCommand(roll, pitch, ref.yaw, thrust)
