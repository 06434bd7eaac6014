"""The fake ArduCopter's main loop, with no I/O (docs/arducopter.md).

:class:`Firmware` owns a plant (``sitl.plant`` facade: ``set_attitude_target``,
``advance``, ``estimate``, ``truth``) and runs ArduCopter's vehicle-side behaviour at
``autopilot.loop_rate_hz`` in sim time. The MAVLink side (:mod:`sitl.server`) turns
messages into the calls below and telemetry out of the properties; tests can drive it
in-process. The pieces, each in its own module as in ArduCopter:

- the flight modes, one class each (``sitl/autopilot/modes/``, ArduCopter/mode.h): the
  current one, :attr:`Firmware.flight_mode`, flies the loop (docs/architecture.md#the-fake-autopilot);
- arming, disarming and auto-disarm (``arming.py``, AP_Arming_Copter, motors.cpp);
- the land detector (``land_detector.py``, land_detector.cpp);
- the EKF failsafe (``failsafe.py``, ekf_check.cpp) and the EKF timeline (``ekf.py``).

What the modes share lives here, as on ArduCopter's ``copter``: the shaped target
:attr:`Firmware.target` and the position controller :attr:`Firmware.pid`
(:class:`~sitl.autopilot.poscontrol.PositionController`, AC_PosControl: the project's
PSC gains, lean atan(a / g) up to ANGLE_MAX), the heading held, home, the motors' spool.
A mode's throttle (vertical thrust / true T_max) is boosted by the target tilt as
``set_throttle_out(..., apply_angle_boost=true)`` does, limited by the spool-up and
handed to the plant with the attitude target.
"""

from __future__ import annotations

import collections
import logging
import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot.arming import FORCE_ARM_MAGIC, Arming
from sitl.autopilot.ekf import EkfReport, EkfTimeline
from sitl.autopilot.failsafe import EkfFailsafe
from sitl.autopilot.land_detector import LandDetector
from sitl.autopilot.modes import MODES, FlightMode, Mode, ModeOutput, mode_from_number
from sitl.autopilot.motors import angle_boost
from sitl.autopilot.params import SITL_MAVLINK_CHANNELS, AutopilotParameters
from sitl.autopilot.poscontrol import PositionController
from sitl.autopilot.scripts import CompanionWatchdog
from sitl.autopilot.shaping import ShapedTarget
from stwind_companion import frames
from stwind_companion.control import Reference, VehicleState
from stwind_companion.control.types import Vec3

__all__ = ["FORCE_ARM_MAGIC", "Firmware", "FlownTarget"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class FlownTarget:
    """What the firmware asked the plant for in the last loop (ATTITUDE_TARGET echo)."""

    quaternion: tuple[float, float, float, float]
    body_rates: Vec3
    throttle_in: float
    throttle_out: float


class Firmware:
    """ArduCopter's vehicle-side logic around a plant (see the module docstring).

    ``airborne`` starts the vehicle booted, EKF healthy, armed and holding its position
    in GUIDED (the scenarios of docs/method.md#scenarios-and-metrics start hovering); otherwise it boots on the ground,
    disarmed in STABILIZE, and follows ``autopilot.boot``.
    """

    def __init__(
        self,
        config,
        plant,
        *,
        wind_params=(0.0, 180.0, 0.0, 0.0, 90.0),
        airborne: bool = False,
        mavlink_channels: int = SITL_MAVLINK_CHANNELS,
    ):
        # Every setting the firmware takes from the configuration is read here.
        self.config = config
        ap = config.autopilot
        self.plant = plant
        self.params = AutopilotParameters(config, wind_params, mavlink_channels)
        self.loop_period_s = 1.0 / ap.loop_rate_hz
        self.ekf = EkfTimeline(ap.boot, ap.faults, skip_boot=airborne, home_lat_deg=ap.home[0])
        self.ekf.sim_glitch.attach(self.params)
        self.land_detector = LandDetector(
            ap.land_detector, config.vehicle.weight_n, plant.max_thrust_n, landed=not airborne
        )
        self.arming = Arming(self, ap.arming_delay_s, ap.land_detector.disarm_after_s)
        self.failsafe = EkfFailsafe(self)
        self.scripts = [CompanionWatchdog(self)] if ap.companion_watchdog else []
        self._t0 = plant.time_s
        plant.set_thrust_linearization_expo(self.params.thrust_expo)
        self.params.on_change("MOT_THST_EXPO", plant.set_thrust_linearization_expo)
        self.params.on_change("ANGLE_MAX", lambda v: self._build_position_controller())
        self._build_position_controller()

        self.texts: collections.deque[tuple[int, str]] = collections.deque(maxlen=200)
        self.saved_params: collections.deque[str] = collections.deque(maxlen=200)
        """Names saved by the firmware itself: each is announced by a PARAM_VALUE, as
        AP_Param::set_and_save does."""
        self.armed = False
        self.spool = 0.0
        """The motors' spool state: 0 = ground idle .. 1 = throttle unlimited."""
        self.home_ned: Vec3 | None = None
        self.rejected_targets = 0
        self._pos_active = False
        state = self.estimate()
        self.target_on(state)
        self.yaw_hold = state.yaw
        """The heading the modes hold (rad), as the attitude controller's target yaw."""
        self.flown = FlownTarget(frames.quaternion_from_euler(0.0, 0.0, state.yaw), (0.0, 0.0, 0.0), 0.0, 0.0)
        # Booted in STABILIZE with the target on the vehicle, at rest: no mode entry yet.
        self.flight_mode: FlightMode = MODES[Mode.STABILIZE](self)
        if airborne:
            x, y, _ = state.position_ned
            self.home_ned = (x, y, 0.0)
            self.armed = True
            self.spool = 1.0
            self.flight_mode = MODES[Mode.GUIDED](self)
            self.flight_mode.init(state)

    # --- time and state ---------------------------------------------------------------

    @property
    def time_boot_s(self) -> float:
        """Sim time since boot (what time_boot_ms carries)."""
        return self.plant.time_s - self._t0

    @property
    def time_boot_ms(self) -> int:
        return round(self.time_boot_s * 1000.0)

    @property
    def mode(self) -> Mode:
        """The current mode's number (HEARTBEAT.custom_mode)."""
        return self.flight_mode.number

    @property
    def land_complete(self) -> bool:
        return self.land_detector.land_complete

    @property
    def failsafe_ekf(self) -> bool:
        return self.failsafe.active

    def estimate(self) -> VehicleState:
        """The EKF's output: the plant's estimate, shifted during a GPS glitch."""
        est = self.plant.estimate()
        dx, dy, dz = self.ekf.position_offset(self.time_boot_s)
        px, py, pz = est.position_ned
        return VehicleState(
            self.time_boot_s,
            (px + dx, py + dy, pz + dz),
            tuple(est.velocity_ned),
            est.roll,
            est.pitch,
            est.yaw,
            tuple(est.body_rates),
        )

    @property
    def ekf_report(self) -> EkfReport:
        return self.ekf.report(self.time_boot_s)

    @property
    def position_ok(self) -> bool:
        return self.ekf_report.position_ok

    @property
    def booted(self) -> bool:
        return self.ekf.booted(self.time_boot_s)

    @property
    def system_status(self) -> int:
        if not self.booted:
            return mavlink.MAV_STATE_BOOT
        if self.failsafe_ekf:
            return mavlink.MAV_STATE_CRITICAL
        if not self.armed or self.land_complete:
            return mavlink.MAV_STATE_STANDBY
        return mavlink.MAV_STATE_ACTIVE

    @property
    def base_mode(self) -> int:
        """GCS_MAVLINK_Copter::base_mode: 1 | 16 | 64, GUIDED_ENABLED (8) while the NE
        position controller counts as active, SAFETY_ARMED (128) when armed."""
        mode = (
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
            | mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        )
        if self._ne_controller_active:
            mode |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        if self.armed:
            mode |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        return mode

    @property
    def _ne_controller_active(self) -> bool:
        """AC_PosControl::is_active_NE as the real firmware reports it: true during boot
        (no loop has run, the update tick equals the scheduler's), true on the ground in
        the position-controlled modes (observed: 89 in GUIDED and LAND while disarmed),
        and in flight whenever the built-in position controller flew the last loop."""
        if not self.booted:
            return True
        if not self.armed or self.land_complete:
            return self.flight_mode.uses_position_controller
        return self._pos_active

    @property
    def landed_state(self) -> int:
        """EXTENDED_SYS_STATE.landed_state."""
        if not self.armed or self.land_complete:
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        if self.flight_mode.taking_off:
            return mavlink.MAV_LANDED_STATE_TAKEOFF
        if self.flight_mode.landing:
            return mavlink.MAV_LANDED_STATE_LANDING
        return mavlink.MAV_LANDED_STATE_IN_AIR

    @property
    def position_controller_target(self) -> Reference | None:
        """The built-in position controller's target while it flies (POSITION_TARGET_LOCAL_NED)."""
        return self.target.reference(self.yaw_hold) if self._pos_active else None

    def text(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (50 characters at most on the wire) and log it."""
        self.texts.append((severity, text[:50]))
        log = logger.warning if severity <= mavlink.MAV_SEVERITY_WARNING else logger.info
        log("t=%.2f %s", self.time_boot_s, text)

    # --- commands (from the MAVLink side) ----------------------------------------------

    def set_mode(self, number: float) -> bool:
        """``Copter::set_mode``: True if the vehicle is now in that mode."""
        mode = mode_from_number(number)
        if mode is None:
            self.text(mavlink.MAV_SEVERITY_WARNING, f"No such mode {int(number) if math.isfinite(number) else number}")
            return False
        if mode == self.mode:
            return True
        new = MODES[mode]
        if self.armed and new.requires_position and not self.position_ok:
            self.text(mavlink.MAV_SEVERITY_WARNING, f"Mode change failed: {mode.name} requires position")
            return False
        if self.armed and new.requires_home and self.home_ned is None:
            self.text(mavlink.MAV_SEVERITY_WARNING, f"Mode change failed: {mode.name} requires home")
            return False
        old = self.mode
        self.enter_mode(mode)
        logger.info("t=%.2f mode %s -> %s", self.time_boot_s, old.name, mode.name)
        return True

    def enter_mode(self, mode: Mode) -> FlightMode:
        """Leave the current mode and enter ``mode`` (already allowed): its ``init``
        from the vehicle's state, the heading held where it points, the position
        controller's integrators restarted (``Copter::set_mode``, then ``init_NE`` in
        flight)."""
        state = self.estimate()
        self.yaw_hold = state.yaw
        self.pid.reset()
        self.flight_mode.exit()
        self.flight_mode = MODES[mode](self)
        self.flight_mode.init(state)
        if self.armed and not self.land_complete:
            self._init_ne_controller()
        return self.flight_mode

    def arm(self, force: bool = False) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM param1 = 1: a MAV_RESULT (``arming.py``)."""
        return self.arming.arm(force)

    def disarm(self, param2: float = 0.0) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM param1 = 0: refused in flight unless forced."""
        return self.arming.disarm(param2)

    def takeoff(self, altitude_m: float) -> int:
        """MAV_CMD_NAV_TAKEOFF: ``altitude_m`` above home; a MAV_RESULT (``Mode::do_user_takeoff``)."""
        if not math.isfinite(altitude_m):
            return mavlink.MAV_RESULT_DENIED
        if not self.armed or not self.land_complete or not self.flight_mode.has_user_takeoff:
            return mavlink.MAV_RESULT_FAILED
        state = self.estimate()
        home_z = self.home_ned[2] if self.home_ned is not None else 0.0
        goal_z = home_z - altitude_m
        if goal_z >= state.position_ned[2]:
            return mavlink.MAV_RESULT_FAILED
        x, y, _ = state.position_ned
        return self.flight_mode.do_user_takeoff_start((x, y, goal_z), state)

    def attitude_target(self, type_mask: int, q, body_rates: Vec3, thrust: float) -> None:
        """SET_ATTITUDE_TARGET, for the current mode (only the guided ones fly it)."""
        for script in self.scripts:
            script.on_attitude_target()
        self.flight_mode.attitude_target(type_mask, q, body_rates, thrust)

    def position_target(
        self, type_mask: int, frame: int, position, velocity, acceleration, yaw: float, yaw_rate: float
    ) -> None:
        """SET_POSITION_TARGET_LOCAL_NED, for the current mode (only GUIDED flies it)."""
        self.flight_mode.position_target(type_mask, frame, position, velocity, acceleration, yaw, yaw_rate)

    def target_rejected(self, reason: str) -> None:
        """Count a malformed target (the mode then holds, ``mode_guided.init(true)``)."""
        self.rejected_targets += 1
        logger.debug("t=%.2f target rejected: %s", self.time_boot_s, reason)

    def inject_ekf_unhealthy(self, duration_s: float) -> None:
        self.ekf.start_unhealthy_spell(self.time_boot_s, duration_s)

    def inject_gps_glitch(self, duration_s: float, offset_m: Vec3) -> None:
        self.ekf.start_gps_glitch(self.time_boot_s, duration_s, offset_m)

    # --- the loop -----------------------------------------------------------------------

    def step(self) -> None:
        """One main-loop period: failsafes -> mode -> attitude/throttle -> land detector,
        auto-disarm -> plant for one period."""
        t = self.time_boot_s
        for severity, text in self.ekf.new_announcements(t):
            self.text(severity, text)
        dt = self.loop_period_s
        self._update_sim_gps_glitch(t, dt)
        state = self.estimate()
        self.land_detector.update_accel(state, dt)
        self.failsafe.check(t)
        for script in self.scripts:
            script.step()
        if not self.armed or (self.land_complete and not self.flight_mode.taking_off):
            self.spool = 0.0  # ground idle
        elif self.arming.delay_over(t):
            spool_time = self.params.spool_time_s
            self.spool = 1.0 if spool_time <= 0.0 else min(1.0, self.spool + dt / spool_time)
        out = self._run_mode(state, dt)
        self._pos_active = out.position_controlled
        if self.armed and not self.land_complete and self.spool < 1.0:
            # Spooling up (ARMING_DELAY, MOT_SPOOL_TIME): the targets wait on the vehicle.
            self.pid.reset()
            self.target_on(state)
        throttle_in = out.throttle if self.armed else 0.0
        cos_actual = math.cos(state.roll) * math.cos(state.pitch)
        throttle_out = (
            angle_boost(throttle_in, out.tilt_rad, cos_actual, self.params.angle_boost)
            if out.angle_boost
            else throttle_in
        )
        throttle_out = min(throttle_out, self.spool) if self.armed else 0.0
        self.flown = FlownTarget(out.quaternion, out.body_rates, throttle_in, throttle_out)
        self.land_detector.update(t, state, self.armed, self.spool >= 1.0, throttle_out, out.tilt_rad, dt)
        if (
            self.params.hover_learning
            and self.armed
            and not self.land_complete
            and out.hover_learnable
            and _hover_conditions(state)
        ):
            self.params.learn_hover_throttle(throttle_out, dt)
        self.arming.auto_disarm_check(t, dt)
        rates = out.body_rates
        self.plant.set_attitude_target(out.quaternion, throttle_out, body_rates=rates if any(rates) else None)
        self.plant.advance(dt)

    def _run_mode(self, state: VehicleState, dt: float) -> ModeOutput:
        """The current mode's run, or ground idle while disarmed or landed (unless the
        mode is taking off)."""
        mode = self.flight_mode
        if not self.armed or (self.land_complete and not mode.demand_takeoff()):
            return mode.ground_idle(state)
        return mode.run(state, dt)

    def _update_sim_gps_glitch(self, t: float, dt: float) -> None:
        """SIM_GPS1_GLTCH_*: the EKF's gate while it fuses GPS; on a position reset the
        target moves with the estimate (``AC_PosControl::handle_ekf_xy_reset``), so the
        vehicle does not fly the jump."""
        if not self.ekf.report(t).position_ok:
            return
        texts, reset = self.ekf.sim_glitch.update(t, dt)
        for severity, text in texts:
            self.text(severity, text)
        if reset is not None:
            self.target.position[0] += reset[0]
            self.target.position[1] += reset[1]

    def take_off(self) -> None:
        """Leave the ground: clear land_complete, restart the loops (the motors spool up)."""
        if self.land_complete:
            self.land_detector.take_off()
            self.pid.reset()
            self.reset_altitude_target()

    # --- the position controller and its target (shared by the modes) -------------------

    def _build_position_controller(self) -> None:
        self.pid = PositionController(self.config, self.params.angle_max_deg)

    def target_on(self, state: VehicleState, moving: bool = False) -> None:
        """Restart the shaped target at the vehicle (with its velocity if ``moving``)."""
        velocity = state.velocity_ned if moving else (0.0, 0.0, 0.0)
        self.target = ShapedTarget(state.position_ned, velocity)

    def reset_altitude_target(self) -> None:
        """Restart the shaped target at the vehicle with its climb rate only."""
        state = self.estimate()
        self.target = ShapedTarget(state.position_ned, (0.0, 0.0, state.velocity_ned[2]))

    def _init_ne_controller(self) -> None:
        """``AC_PosControl::init_NE_controller``: the target starts at the vehicle's
        acceleration (the IMU's, earth frame) and the velocity integrators at what the
        attitude target leans for beyond it, so a vehicle handed over leaning into a
        wind keeps leaning into it instead of drifting until the integrators catch up."""
        accel = self.plant.truth.acceleration_ned
        self.target.acceleration[0], self.target.acceleration[1] = accel[0], accel[1]
        self.pid.init_xy(*frames.euler_from_quaternion(self.flown.quaternion), accel[:2])


def _hover_conditions(state: VehicleState) -> bool:
    """Copter::update_throttle_hover: climb rate under 60 cm/s, lean under 5 deg."""
    level = math.radians(5.0)
    return abs(state.velocity_ned[2]) < 0.6 and abs(state.roll) < level and abs(state.pitch) < level
