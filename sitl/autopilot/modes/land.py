"""LAND (ArduCopter/mode_land.cpp) and the descent RTL ends with.

Hold the horizontal position (while the EKF has one), descend at LAND_SPEED below
LAND_ALT_LOW (faster above); the land detector (``sitl/autopilot/land_detector.py``)
then declares the touchdown and the firmware disarms.
"""

from __future__ import annotations

from sitl.autopilot.modes.base import FlightMode, ModeOutput
from sitl.autopilot.modes.numbers import Mode
from sitl.autopilot.shaping import POS_P
from sitl.plant.attitude_laws import sqrt_controller
from stwind_companion.control import VehicleState

LAND_RELAX_TC_S = 0.16
"""POSCONTROL_RELAX_TC: the time constant soften_for_landing_NE pulls the target with."""


class LandDescent:
    """``Mode::land_run_horizontal_control`` / ``land_run_vertical_control`` (mode.cpp),
    flown by ``mode`` (LAND, or RTL's final phase).

    ``control_position`` is ModeLand's: with it the shaped target holds the horizontal
    position; without (no EKF position at entry, or lost since: it is never regained)
    the vehicle descends level with no horizontal control (``land_nogps_run``).
    """

    def __init__(self, mode: FlightMode, control_position: bool):
        self.mode = mode
        self.control_position = control_position

    def speed_m_s(self, state: VehicleState) -> float:
        """The descent rate (m/s, down): it approaches LAND_ALT_LOW along a
        sqrt_controller curve (PSC_D_POS_P, WPNAV_ACCEL_Z), between LAND_SPEED and
        LAND_SPEED_HIGH (measured from 12 m: the descent peaks at 1.3 m/s, not 1.5)."""
        fw = self.mode.fw
        height = (fw.home_ned[2] if fw.home_ned is not None else 0.0) - state.position_ned[2]
        p = fw.params
        approach = sqrt_controller(height - max(p.land_alt_low_m, 1.0), POS_P, p.wpnav_accel_z_m_s2, fw.loop_period_s)
        return min(p.land_speed_high_m_s, max(p.land_speed_m_s, approach))

    def run(self, state: VehicleState, dt: float) -> ModeOutput:
        fw = self.mode.fw
        p = fw.params
        speed = self.speed_m_s(state)
        if self.control_position and fw.position_ok:
            fw.target.move_at((0.0, 0.0, speed), p.wpnav_accel_m_s2, p.wpnav_accel_z_m_s2, dt)
            maybe_landed = fw.land_detector.maybe_landed
            if maybe_landed:
                # AC_PosControl::soften_for_landing_NE: on the ground the target decays
                # onto the vehicle and the integrators hold, so an offset it cannot fly
                # off does not wind the lean up.
                k = dt / (dt + LAND_RELAX_TC_S)
                for i in range(2):
                    fw.target.position[i] += k * (state.position_ned[i] - fw.target.position[i])
            return self.mode.fly_held_target(state, dt, xy_limited=maybe_landed)
        self.control_position = False
        return self.mode.fly_level_climb(state, fw.yaw_hold, -speed, dt)


class ModeLand(FlightMode):
    number = Mode.LAND
    allows_arming = False
    uses_position_controller = True

    def init(self, state: VehicleState) -> None:
        self.fw.target_on(state, moving=True)
        self.descent = LandDescent(self, self.fw.position_ok)

    @property
    def landing(self) -> bool:
        return True

    def without_position(self) -> None:
        """Land with no horizontal control from now on (an EKF failsafe's LAND:
        ``Copter::position_ok`` is false while ``failsafe.ekf`` is set)."""
        self.descent.control_position = False

    def run(self, state: VehicleState, dt: float) -> ModeOutput:
        return self.descent.run(state, dt)
