"""The companion's supervisor: one state machine around the outer loop (docs/method.md#engagement).

States (each change is logged, written to the flight's events and sent as STATUSTEXT):

    CONNECTING -> WAITING_HEALTHY -> ENGAGING -> TAKEOFF -> TRACKING -> LANDING -> DONE
                                        (auto only)              plus LINK_LOST, YIELDED

- WAITING_HEALTHY: autopilot heartbeat, EKF flags (``supervisor.ekf_required_flags``)
  and fresh position samples. Engage policy ``auto``: the companion sets GUIDED, arms
  (re-trying while pre-arm checks refuse) and sends NAV_TAKEOFF to the mission altitude
  (ENGAGING, then TAKEOFF while the autopilot climbs). ``on_guided``: the pilot arms
  and flies; the companion takes over when the pilot selects GUIDED in the air, and
  flies the mission from where the vehicle is.
- TRACKING: one control cycle per accepted LOCAL_POSITION_NED (with the newest
  ATTITUDE, docs/method.md#latency), dt from time_boot_ms; the setpoint is limited and encoded by
  :class:`~stwind_companion.mavlink.setpoint.SetpointEncoder` with the learned thrust
  scale. Yaw is held at its engage value.
- Pilot override: a HEARTBEAT whose mode is not GUIDED/GUIDED_NOGPS stops the setpoints
  before the next sample is flown; the companion never changes the mode back (YIELDED).
  ``on_guided`` re-engages when the pilot selects GUIDED again in the air (never after
  a wind alarm); ``auto`` does not.
- Link loss: no accepted sample for ``link.timeout_s`` -> LINK_LOST, nothing is sent
  (ArduCopter's GUID_TIMEOUT then levels the vehicle). Back within ``link.resume_s``
  (vehicle time, from time_boot_ms) and still GUIDED -> the controller restarts from
  the current state; longer -> LAND. Nothing is requested while the link is down: the
  companion cannot see a pilot who took over meanwhile, and must not override them.
- Wind alarm (docs/method.md#wind-alarm, :class:`~stwind_companion.alarm.WindAlarm` on the always-live
  :class:`~stwind_companion.app.estimation.WindMonitor`): the warning is a STATUSTEXT
  once per episode; the alarm is a CRITICAL STATUSTEXT naming the force, then LAND.
- LANDING: MAV_CMD_DO_SET_MODE LAND, confirmed from HEARTBEAT.custom_mode, re-tried and
  escalated (CRITICAL, re-requested every ``link.land_retry_s``) while it does not take;
  until it does, the companion keeps the vehicle holding its last reference. Touchdown
  is detected from telemetry; if the autopilot has not disarmed ``disarm_wait_s`` later
  (its land detector needs a small lean, docs/arducopter.md#land-and-the-land-detector),
  "landed, still armed" is reported, and
  the companion disarms only if ``disarm_on_touchdown``.

Hooks for the service wrapper (:mod:`stwind_companion.service`): ``state_callbacks`` (called with old state,
new state, reason), ``cycle_callbacks`` (once per accepted sample: a watchdog ping),
:meth:`request_landing` and :meth:`abort` for a clean shutdown.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass, field

from stwind_companion.alarm import AlarmLevel, WindAlarm
from stwind_companion.app.estimation import ThrustScale, WindMonitor
from stwind_companion.app.recording import Recorder
from stwind_companion.control import thrust_acceleration_xy
from stwind_companion.control.types import MIN_THRUST_COSINE, Reference
from stwind_companion.frames import GRAVITY_M_S2, euler_from_quaternion, tilt_angle
from stwind_companion.mavlink.commands import OptionalParamRead, TxStatus
from stwind_companion.mavlink.setpoint import SetpointEncoder, SetpointError
from stwind_companion.mavlink.telemetry import MODE_GUIDED, MODE_LAND
from stwind_companion.mavlink.vehicle import land_capacity_n
from stwind_companion.trajectory import Join

log = logging.getLogger(__name__)

ECHO_MAX_AGE_S = 0.25
"""An ATTITUDE_TARGET older than this (vehicle time) says nothing about the thrust now."""

ECHO_MATCH = 0.05
"""Normalized thrust: an echo further than this from our setpoint means it is not flown."""

CAPACITY_MARGIN = 0.75
"""docs/method.md#wind-alarm: warn when the alarm level exceeds this fraction of m g tan(ANGLE_MAX)."""


LATENCY_SAMPLES_NEEDED = 3
"""TIMESYNC answers before the loop latency counts as measured (engaging waits for them)."""
WATCHDOG_GRACE_S = 2.0
"""After a link loss, how long (vehicle s) a switch to the watchdog's mode is still taken
for the watchdog's (its heartbeat may follow the first telemetry)."""
OVERDUE_PROBE_PERIOD_S = 0.1
"""TIMESYNC probe period (vehicle s) while an answer is overdue."""


class FlightState(enum.StrEnum):
    CONNECTING = "CONNECTING"
    WAITING_HEALTHY = "WAITING_HEALTHY"
    ENGAGING = "ENGAGING"
    TAKEOFF = "TAKEOFF"
    TRACKING = "TRACKING"
    LANDING = "LANDING"
    LINK_LOST = "LINK_LOST"
    YIELDED = "YIELDED"
    DONE = "DONE"


FLYING_STATES = (
    FlightState.TAKEOFF,
    FlightState.TRACKING,
    FlightState.LANDING,
    FlightState.LINK_LOST,
    FlightState.YIELDED,
)


@dataclass
class FlightOutcome:
    """How the flight went; ``ok`` is what ``run`` and ``demo`` turn into the exit status."""

    ok: bool = False
    reason: str = ""
    error: str | None = None
    touchdown_time_s: float | None = None
    landed_disarmed: bool = False
    landed_still_armed: bool = False
    alarm_time_s: float | None = None
    land_requested_time_s: float | None = None
    land_confirmed_time_s: float | None = None
    land_request_failures: int = 0
    warnings: int = 0
    link_losses: list[tuple[float, float]] = field(default_factory=list)  # (vehicle time back, gap s)
    transitions: list[tuple[float | None, str, str, str]] = field(default_factory=list)


class Supervisor:
    """Drives one flight; call :meth:`step` after every ``vehicle.pump``."""

    def __init__(
        self,
        config,
        vehicle,
        controller,
        mission,
        *,
        hover_throttle: float,
        autopilot_angle_max_rad: float | None = None,
        flight_log=None,
        watchdog_mode: int | None = None,
    ):
        self.config = config
        self.watchdog_mode = watchdog_mode
        """The mode the autopilot's companion watchdog switches to when our setpoints stop
        (STW_WD_MODE, docs/arducopter.md#companion-watchdog); None without the script."""
        self._link_back_at: float | None = None
        self._watchdog_read = None  # OptionalParamRead of STW_WD_MODE, while it is out
        self._watchdog_asked = False
        self.vehicle = vehicle
        self.decoder = vehicle.decoder
        self.ctl = controller
        self.mission = mission
        sup = config.supervisor
        self.policy = sup.engage
        self.sup = sup
        self.link_cfg = config.link
        self.compensate_latency = config.controller.latency_compensation == "measured"
        self.thrust = ThrustScale(config, hover_throttle)
        self.encoder = SetpointEncoder.from_config(config, self.thrust.mapping)
        self.monitor = WindMonitor(config)
        self.alarm = WindAlarm.from_config(config, autopilot_angle_max_rad)
        self.outcome = FlightOutcome()
        self.recorder = Recorder(config, vehicle, controller, self.alarm, self.thrust, self.monitor, flight_log)
        self.state = FlightState.CONNECTING
        self.state_callbacks: list = []
        self.cycle_callbacks: list = []
        self._next_probe_t = -math.inf
        self._state_since = vehicle.now()
        self._last_sample = None
        self._last_sample_at: float | None = None
        self._ground = None  # (x, y, z) NED of the ground, tracked while disarmed
        self._engage_step: str | None = None
        self._engage_started = 0.0
        self._tx = None
        self._retry_at: float | None = None
        self._takeoff_t0: float | None = None
        self._traj = None  # the mission as flown: joined from the vehicle's state
        self._mission_traj = None  # the mission itself
        self._flown_thrust_n: float | None = None  # thrust the vehicle flew over the last step
        self._mission_t0 = 0.0
        self._shift = (0.0, 0.0, 0.0)  # accumulated EKF position resets
        self._hold_ref: Reference | None = None
        self._land_tx = None
        self._land_retry_at: float | None = None
        self._lost_from: FlightState | None = None
        self._touch_since: float | None = None
        self._last_setpoint = None  # sent on the previous sample
        self._last_ref: Reference | None = None
        self._armed_seen = False
        self._disarm_tx = None
        self._wait_reason: str | None = None
        self._reengage_refused = False
        self._check_capacity(autopilot_angle_max_rad)

    # --- public ------------------------------------------------------------------------

    @property
    def done(self) -> bool:
        return self.state is FlightState.DONE

    @property
    def record(self):
        """The TRACKING cycles' numbers (:class:`~stwind_companion.app.recording.TrackingRecord`)."""
        return self.recorder.record

    @property
    def vehicle_time_s(self) -> float | None:
        """Newest vehicle time (s since boot, from time_boot_ms)."""
        return self._vehicle_time()

    @property
    def mission_start_s(self) -> float | None:
        """Vehicle time (s since boot) the current mission started; None before."""
        return self._mission_t0 if self._traj is not None else None

    @property
    def reference_trajectory(self):
        """The mission as flown, joined from the vehicle's state at the last engagement
        (mission time; before any EKF reset shift); None before the first."""
        return self._traj

    def start(self) -> None:
        """Connection set up (streams, parameters): start waiting for a healthy vehicle."""
        self._set_state(FlightState.WAITING_HEALTHY, "connected")
        if self.watchdog_mode is not None:
            self._announce_watchdog()

    def _announce_watchdog(self) -> None:
        self._event("watchdog", f"companion watchdog on the autopilot: mode {self.watchdog_mode} when setpoints stop")

    def request_landing(self, reason: str) -> None:
        """Land now if the companion is in control (e.g. the service is stopping)."""
        if self.state in (FlightState.TAKEOFF, FlightState.TRACKING, FlightState.LINK_LOST):
            self._begin_landing(reason)

    def abort(self, reason: str) -> None:
        """Stop commanding and end (the autopilot keeps its mode: GUID_TIMEOUT levels it)."""
        if not self.done:
            self._finish(False, reason, error=reason)

    def step(self, sample) -> None:
        if self.done:
            return
        self._check_mode()
        if sample is not None:
            self._on_sample(sample)
        self._on_tick()

    def status_line(self) -> str:
        tracked = self._last_ref if self.state is FlightState.TRACKING else None
        return self.recorder.status_line(self.state, self._last_sample, tracked)

    # --- state changes -----------------------------------------------------------------

    def _vehicle_time(self) -> float | None:
        return self._last_sample.state.time_s if self._last_sample else self.decoder.time_boot_s

    def _set_state(self, new: FlightState, reason: str) -> None:
        old = self.state
        if new is old:
            return
        self.state = new
        self._state_since = self.vehicle.now()
        t = self._vehicle_time()
        self.outcome.transitions.append((t, old.value, new.value, reason))
        level = logging.WARNING if new in (FlightState.LINK_LOST, FlightState.YIELDED) else logging.INFO
        log.log(level, "%s -> %s: %s", old.value, new.value, reason)
        self.recorder.event(t, "state", f"{old.value} -> {new.value}: {reason}")
        severity = "WARNING" if level == logging.WARNING else "NOTICE" if new is FlightState.DONE else "INFO"
        self.vehicle.send_statustext(severity, f"STW {new.value}: {reason}")
        for cb in self.state_callbacks:
            cb(old, new, reason)

    def _event(self, kind: str, text: str, severity: str | None = None, level=logging.INFO) -> None:
        log.log(level, "%s", text)
        self.recorder.event(self._vehicle_time(), kind, text)
        if severity:
            self.vehicle.send_statustext(severity, text)

    def _finish(self, ok: bool, reason: str, error: str | None = None) -> None:
        self.outcome.ok = ok
        self.outcome.reason = reason
        self.outcome.error = error
        self.outcome.warnings = self.alarm.warning_episodes
        self._set_state(FlightState.DONE, reason)

    def _check_capacity(self, angle_max_rad: float | None) -> None:
        if angle_max_rad is None:
            log.warning("autopilot ANGLE_MAX unknown: cannot check the alarm level against its LAND capacity")
            return
        capacity = land_capacity_n(self.config.vehicle.mass_kg, angle_max_rad)
        if self.alarm.alarm_force_n > CAPACITY_MARGIN * capacity:
            self._event(
                "config",
                f"wind alarm {self.alarm.alarm_force_n:.3g} N above 75% of the LAND capacity "
                f"{capacity:.1f} N (ANGLE_MAX {math.degrees(angle_max_rad):.0f} deg)",
                "WARNING",
                logging.WARNING,
            )

    # --- mode / override ----------------------------------------------------------------

    def _check_mode(self) -> None:
        status = self.decoder.status
        if status is None:
            return
        if status.armed:
            self._armed_seen = True
        elif self._armed_seen and (self.state in FLYING_STATES or self.state is FlightState.ENGAGING):
            self._disarmed()
            return
        if self.state in (FlightState.TRACKING, FlightState.TAKEOFF) and not status.guided:
            if self._watchdog_braked(status):
                self._begin_landing(f"the autopilot's watchdog switched to {status.mode} during the link loss")
            else:
                self._yield(status)
        elif self.state is FlightState.LANDING and not status.guided:
            if status.custom_mode == MODE_LAND:
                if self.outcome.land_confirmed_time_s is None:
                    self.outcome.land_confirmed_time_s = self._vehicle_time()
                    self._event("land", "LAND confirmed by HEARTBEAT")
            elif not (status.custom_mode == self.watchdog_mode and self._land_tx is not None):
                self._yield(status)  # else: braked by the watchdog, our LAND on its way
        elif self.state is FlightState.ENGAGING and self._engage_step in ("arm", "takeoff") and not status.guided:
            self._yield(status)
        elif self.state is FlightState.LINK_LOST and not status.guided:
            # Heartbeats without position (e.g. the EKF lost it): the autopilot or the pilot
            # changed mode meanwhile; the companion follows, it does not fight it.
            if status.custom_mode == MODE_LAND:
                self._lost_from = None
                t = self._vehicle_time()
                self.outcome.land_requested_time_s = self.outcome.land_requested_time_s or t
                self.outcome.land_confirmed_time_s = self.outcome.land_confirmed_time_s or t
                self._set_state(FlightState.LANDING, "no position telemetry; the autopilot is in LAND")
            elif self._watchdog_braked(status):
                self._lost_from = None
                self._begin_landing(f"the autopilot's watchdog switched to {status.mode} during the link loss")
            else:
                self._yield(status)

    def _watchdog_answered(self) -> None:
        """The read of STW_WD_MODE asked for once the vehicle is healthy (if connect found
        none: the script's parameters appear seconds after the autopilot boots, and SITL's
        clock starts with our connection) is over; no answer means no script."""
        tx, self._watchdog_read = self._watchdog_read, None
        if tx.value is not None:
            self.watchdog_mode = int(tx.value)
            self._announce_watchdog()

    def _watchdog_braked(self, status) -> bool:
        """The mode is the companion watchdog's and our setpoints had stopped (a link loss in
        progress or just over): the autopilot braked for us, no pilot chose it."""
        if self.watchdog_mode is None or status.custom_mode != self.watchdog_mode:
            return False
        recent = self._link_back_at is not None and self._vehicle_time() - self._link_back_at <= WATCHDOG_GRACE_S
        return self.state is FlightState.LINK_LOST or recent

    def _yield(self, status) -> None:
        self._cancel_pending(f"pilot selected {status.mode}")
        self._set_state(FlightState.YIELDED, f"mode is {status.mode}: pilot in control, companion not commanding")

    def _cancel_pending(self, reason: str) -> None:
        """No re-sent LAND, arm or take-off may reach a vehicle the pilot has taken over."""
        for tx in (self._tx, self._land_tx, self._disarm_tx):
            if tx is not None:
                tx.cancel(reason)
        self._tx = self._land_tx = self._disarm_tx = None
        self._retry_at = self._land_retry_at = None

    def _disarmed(self) -> None:
        touched = self.outcome.touchdown_time_s is not None
        if touched or self.state in (FlightState.LANDING, FlightState.YIELDED):
            self.outcome.landed_disarmed = True
            self._finish(True, "landed and disarmed" if touched else "disarmed by the autopilot")
        else:
            self._finish(False, f"vehicle disarmed in {self.state.value}", error="disarmed in flight")

    # --- per sample ----------------------------------------------------------------------

    def _on_sample(self, sample) -> None:
        state = sample.state
        status = self.decoder.status
        armed = status is not None and status.armed
        if any(sample.position_reset_ned):
            self._shift = tuple(a + b for a, b in zip(self._shift, sample.position_reset_ned))
            if self._ground is not None:
                self._ground = tuple(a + b for a, b in zip(self._ground, sample.position_reset_ned))
            self._event(
                "telemetry",
                "EKF position reset of ({:.2f}, {:.2f}, {:.2f}) m: reference shifted".format(
                    *sample.position_reset_ned
                ),
                "WARNING",
                logging.WARNING,
            )
        if not armed:
            self._ground = state.position_ned
        self._last_sample_at = sample.received_at
        gap = sample.dt_s
        self._last_sample = sample

        # Estimates first: they use the thrust applied over the step that just ended.
        last_sp = self._last_setpoint
        self._last_setpoint = None
        applied = None
        if armed:
            unscaled = self._flown_thrust_unscaled(state, last_sp)
            applied = unscaled * self.thrust.scale if unscaled is not None else None
            force = self.monitor.update(state, gap, applied)
            airborne = self._altitude(state) > self.sup.airborne_altitude_m
            self.thrust.update(state, gap, unscaled if airborne else None)
        else:
            self.monitor.reset()
            force = (0.0, 0.0)
        self._flown_thrust_n = applied
        if self.state is FlightState.LINK_LOST or (
            self.state in (FlightState.TRACKING, FlightState.LANDING)
            and gap is not None
            and gap > self.link_cfg.timeout_s
        ):
            self._link_back(gap if gap is not None else math.inf)
            if self.done:
                return
        if self.compensate_latency and self.decoder.latency.median_s is not None:
            self.ctl.latency_s = self.decoder.latency.median_s
        if self._watchdog_read is not None and not self._watchdog_read.pending:
            self._watchdog_answered()
        if self.state in FLYING_STATES:
            self._alarm(state.time_s, force)
        if self.state is FlightState.TRACKING and self._latency_too_high(state.time_s):
            self._begin_landing(
                f"link latency {self.decoder.latency.estimate_s(state.time_s) * 1000:.0f} ms above "
                f"link.latency_max_s {self.link_cfg.latency_max_s * 1000:.0f} ms"
            )

        ref = None
        setpoint = None
        if self.state is FlightState.WAITING_HEALTHY:
            self._waiting(sample)
        elif self.state is FlightState.TAKEOFF:
            self._takeoff(sample)
        elif self.state is FlightState.YIELDED:
            self._yielded(sample)
        if self.state is FlightState.TRACKING:
            t_m = state.time_s - self._mission_t0
            if t_m >= self._traj.duration_s:
                self._begin_landing("mission complete")
            else:
                ref = self._shifted(self._traj.reference(t_m))
                # the laws act on the state predicted latency_s ahead, so on the
                # reference there too (docs/method.md#latency); the log keeps ref at t
                lead = self.ctl.latency_s
                setpoint = self._command(
                    sample, ref if lead <= 0.0 else self._shifted(self._traj.reference(t_m + lead))
                )
                self.recorder.track(state, t_m, ref, force)
        if self.state is FlightState.LANDING:
            # Until the autopilot accepts LAND the companion keeps the vehicle where it is;
            # after the ACK the mode has changed (the heartbeat confirms it later).
            if not self._land_accepted():
                setpoint = self._command(sample, self._hold_ref)
                ref = self._hold_ref if setpoint is not None else None
            self._touchdown(sample)
        elif self.state is FlightState.YIELDED:
            self._touchdown(sample)
        self._last_ref = ref
        if state.time_s >= self._next_probe_t:
            # quicker until the latency is known, and while an answer is overdue (a
            # stalled uplink then shows in LoopLatency.overdue_s within ~0.1 s)
            lat = self.decoder.latency
            if len(lat.samples) < LATENCY_SAMPLES_NEEDED:
                period = 0.0
            elif lat.oldest_unanswered_s(state.time_s) > 0.5 * self.link_cfg.latency_max_s:
                period = OVERDUE_PROBE_PERIOD_S
            else:
                period = self.link_cfg.latency_probe_period_s
            self._next_probe_t = state.time_s + period
            self.vehicle.probe_latency()
        self.recorder.publish(state, force)
        self.recorder.row(self.state, sample, ref, setpoint, force)
        for cb in self.cycle_callbacks:
            cb()

    def _flown_thrust_unscaled(self, state, last_sp) -> float | None:
        """Thrust (N, under the reported hover throttle) the autopilot flew over the last step.

        Our own setpoint when the ATTITUDE_TARGET echo confirms it is being flown (or no
        echo is fresh); otherwise the echo's throttle_in through the same mapping (the
        autopilot flying itself: take-off, LAND, a mode change not yet in a heartbeat);
        None when neither is known.
        """
        echo = self.decoder.attitude_target
        fresh = echo is not None and abs(echo.time_boot_ms * 1e-3 - state.time_s) <= ECHO_MAX_AGE_S
        if last_sp is not None and (not fresh or abs(echo.thrust - last_sp.thrust_normalized) <= ECHO_MATCH):
            return self.encoder.unscaled_thrust_n(last_sp)
        if not fresh or not math.isfinite(echo.thrust):
            return None
        tilt = tilt_angle(*euler_from_quaternion(echo.q)[:2])
        return self.thrust.mapping.from_normalized(echo.thrust, tilt) / self.thrust.scale

    def _shifted(self, ref: Reference) -> Reference:
        if not any(self._shift):
            return ref
        p = tuple(a + b for a, b in zip(ref.position_ned, self._shift))
        return Reference(p, ref.velocity_ned, ref.acceleration_ned, ref.yaw)  # type: ignore[arg-type]

    def _command(self, sample, ref: Reference):
        """One outer-loop cycle; the setpoint sent, or None when nothing could be sent."""
        status = self.decoder.status
        if status is None or not status.guided:
            return None  # never command outside GUIDED / GUIDED_NOGPS
        cmd = self.ctl.update(sample.state, ref, sample.dt_s or 0.0)
        try:
            setpoint = self.encoder.encode(cmd)
        except SetpointError as exc:
            self._event("control", f"command not sent: {exc}; controller reset", level=logging.ERROR)
            self.ctl.reset()
            return None
        self.vehicle.send_setpoint(setpoint, int(round(sample.state.time_s * 1000.0)))
        self._last_setpoint = setpoint
        return setpoint

    def _altitude(self, state) -> float:
        ground_z = self._ground[2] if self._ground is not None else 0.0
        return ground_z - state.position_ned[2]

    # --- states ------------------------------------------------------------------------

    def _healthy(self) -> tuple[bool, str]:
        status = self.decoder.status
        if status is None:
            return False, "no heartbeat"
        if not self.decoder.ekf_healthy(self.sup.ekf_required_flags):
            flags = self.decoder.ekf_flags
            return (
                False,
                f"EKF flags {flags if flags is not None else 'not received'} (need {self.sup.ekf_required_flags})",
            )
        if len(self.decoder.latency.samples) < LATENCY_SAMPLES_NEEDED:
            return False, "measuring the link latency (TIMESYNC)"
        if self._latency_too_high(self.decoder.time_boot_s):
            return False, (
                f"link latency {self.decoder.latency.median_s * 1000:.0f} ms above link.latency_max_s "
                f"{self.link_cfg.latency_max_s * 1000:.0f} ms: not engaging"
            )
        return True, "healthy"

    def _latency_too_high(self, now_s: float | None) -> bool:
        """The median of at least 3 answers above what the laws tolerate, or answers
        overdue at sample time ``now_s`` for as long as a link loss (an uplink that has
        died; a spike shorter than that is the median's to judge)."""
        lat = self.decoder.latency
        if len(lat.samples) < LATENCY_SAMPLES_NEEDED:
            return False
        if lat.median_s > self.link_cfg.latency_max_s:
            return True
        silent_s = max(self.link_cfg.latency_max_s, self.link_cfg.timeout_s)
        return now_s is not None and lat.overdue_s(now_s) > silent_s

    def _waiting(self, sample) -> None:
        healthy, why = self._healthy()
        status = self.decoder.status
        if healthy and not self._watchdog_asked and self.watchdog_mode is None:
            self._watchdog_asked = True
            self._watchdog_read = self.vehicle.submit(
                OptionalParamRead("STW_WD_MODE", self.config.mavlink.param_timeout_s)
            )
        if self.policy == "auto":
            if status is not None and status.armed:
                self._finish(
                    False,
                    "vehicle already armed: auto engage starts from a disarmed vehicle on the ground",
                    error="already armed",
                )
            elif healthy:
                self._engage_started = self.vehicle.now()
                self._set_state(FlightState.ENGAGING, "vehicle healthy: GUIDED, arm, take off")
                self._engage_step = "mode"
                self._tx = self.vehicle.set_mode(MODE_GUIDED)
            return
        # on_guided: wait for the pilot to select GUIDED in the air
        airborne = self._altitude(sample.state) > self.sup.airborne_altitude_m
        if healthy and status.armed and status.guided and airborne:
            self._engage_here(sample, "pilot selected GUIDED in the air")
        else:
            why = why if not healthy else "waiting for the pilot to select GUIDED in the air"
            if why != self._wait_reason:
                self._wait_reason = why
                log.info("waiting: %s", why)

    def _takeoff(self, sample) -> None:
        target = self.mission.altitude_m
        h = self._altitude(sample.state)
        if h >= self.sup.takeoff_reached_fraction * target:
            # From where the take-off ended (it drifts in wind), at the mission altitude.
            x, y, _ = sample.state.position_ned
            gz = self._ground[2] if self._ground is not None else 0.0
            self._engage(sample, (x, y, gz - target), f"take-off reached {h:.2f} m")
        elif sample.state.time_s - (self._takeoff_t0 or sample.state.time_s) > self.sup.takeoff_timeout_s:
            self._begin_landing(f"take-off reached only {h:.2f} m of {target:g} m in {self.sup.takeoff_timeout_s:g} s")

    def _yielded(self, sample) -> None:
        status = self.decoder.status
        if self.policy != "on_guided" or status is None or not (status.armed and status.guided):
            return
        if self.alarm.alarmed:
            if not self._reengage_refused:
                self._reengage_refused = True
                self._event(
                    "engage",
                    "GUIDED selected after a wind alarm: companion does not re-engage; land manually",
                    "CRITICAL",
                    logging.ERROR,
                )
            return
        if self._altitude(sample.state) > self.sup.airborne_altitude_m:
            self._engage_here(sample, "pilot selected GUIDED again")

    def _engage_here(self, sample, reason: str) -> None:
        self._engage(sample, sample.state.position_ned, reason)

    def _engage(self, sample, origin, reason: str) -> None:
        self._mission_traj = self.mission.trajectory(tuple(origin), sample.state.yaw)
        self._shift = (0.0, 0.0, 0.0)
        self._mission_t0 = sample.state.time_s
        self._join(sample, 0.0)
        self._set_state(FlightState.TRACKING, f"{reason}; flying {self.mission.name} ({self._traj.duration_s:g} s)")

    def _join(self, sample, t_mission: float) -> None:
        """Bumpless (re-)engagement (docs/method.md#engagement): the reference restarts at
        the vehicle's position, velocity and acceleration and joins the mission at
        ``t_mission``; the controller restarts at the attitude and thrust being flown."""
        state = sample.state
        thrust, disturbance = self._vehicle_effort(state)
        a_thr = thrust_acceleration_xy(thrust, self.ctl.mass_kg, state.roll, state.pitch, state.yaw)
        accel = (a_thr[0] + disturbance[0], a_thr[1] + disturbance[1], 0.0)
        start = Reference(
            tuple(p - d for p, d in zip(state.position_ned, self._shift)), tuple(state.velocity_ned), accel
        )  # type: ignore[arg-type]
        eng = self.config.controller.engagement
        self._traj = Join(self._mission_traj, start, t_mission, eng.accel_max_m_s2, eng.jerk_max_m_s3)
        self.ctl.engage(state, self._shifted(self._traj.reference(t_mission)), thrust, disturbance)

    def _vehicle_effort(self, state) -> tuple[float, tuple[float, float]]:
        """The thrust (N) the vehicle is flying and the wind already estimated (m/s^2):
        where the controller must start so that its first command changes nothing."""
        thrust = self._flown_thrust_n
        if thrust is None or not math.isfinite(thrust):
            cc = max(MIN_THRUST_COSINE, math.cos(state.roll) * math.cos(state.pitch))
            thrust = self.ctl.mass_kg * GRAVITY_M_S2 / cc
        return thrust, self.monitor.observer.disturbance_accel_m_s2

    def _restart_controller(self, sample, ref: Reference) -> None:
        thrust, disturbance = self._vehicle_effort(sample.state)
        self.ctl.engage(sample.state, ref, thrust, disturbance)

    def _begin_landing(self, reason: str) -> None:
        s = self._last_sample
        if self._last_ref is not None:
            p = self._last_ref.position_ned
        else:
            p = s.state.position_ned if s else (0.0, 0.0, 0.0)
        self._hold_ref = Reference(tuple(p), yaw=self._last_ref.yaw if self._last_ref else (s.state.yaw if s else 0.0))
        self.outcome.land_requested_time_s = self._vehicle_time()
        self._set_state(FlightState.LANDING, reason)
        self._land_tx = self.vehicle.set_mode(MODE_LAND)

    def _land_accepted(self) -> bool:
        tx = self._land_tx
        return self.outcome.land_confirmed_time_s is not None or (tx is not None and tx.acked and tx.pending)

    def _alarm(self, t: float, force) -> None:
        event = self.alarm.update(t, force)
        if event is None:
            return
        if event.level is AlarmLevel.WARNING:
            self._event("wind", event.message(), "WARNING", logging.WARNING)
            return
        self.outcome.alarm_time_s = t
        self._event("wind", event.message(), "CRITICAL", logging.CRITICAL)
        if self.state in (FlightState.TAKEOFF, FlightState.TRACKING):
            self._begin_landing(f"wind alarm at {event.force_n:.1f} N")
        elif self.state is FlightState.YIELDED:
            self._event("wind", "pilot in control: land now", "CRITICAL", logging.CRITICAL)

    def _touchdown(self, sample) -> None:
        state = sample.state
        status = self.decoder.status
        if self.outcome.touchdown_time_s is None:
            low = self._altitude(state) < self.sup.touchdown_altitude_m
            still = abs(state.velocity_ned[2]) < self.sup.touchdown_speed_m_s
            if not (low and still):
                self._touch_since = None
                return
            if self._touch_since is None:
                self._touch_since = state.time_s
            if state.time_s - self._touch_since < self.sup.touchdown_hold_s:
                return
            self.outcome.touchdown_time_s = state.time_s
            self._event(
                "land",
                f"touchdown at t={state.time_s:.1f} s, {self._altitude(state):.2f} m above take-off ground",
                "INFO",
            )
        if status is None or not status.armed:
            return  # _check_mode finishes on the disarm
        waited = state.time_s - self.outcome.touchdown_time_s
        if waited < self.sup.disarm_wait_s or self.outcome.landed_still_armed:
            return
        self.outcome.landed_still_armed = True
        self._event(
            "land",
            f"landed, still armed ({waited:.1f} s after touchdown): the autopilot's land detector did not fire",
            "CRITICAL",
            logging.ERROR,
        )
        if self.sup.disarm_on_touchdown:
            self._disarm_tx = self.vehicle.disarm()
        else:
            self._finish(True, "landed, still armed: disarm from the RC or ground station")

    # --- link ----------------------------------------------------------------------------

    def _link_back(self, gap: float) -> None:
        """Telemetry is back after ``gap`` s of vehicle time: resume, yield or land."""
        resumed = self._lost_from or self.state
        self._lost_from = None
        if gap <= self.link_cfg.timeout_s and resumed in (
            FlightState.TAKEOFF,
            FlightState.TRACKING,
            FlightState.LANDING,
        ):
            # the vehicle's clock shows no gap: this host (or the simulator) stalled, the
            # link did not; the vehicle flew the last setpoint throughout, so the
            # controller's state is still its own and the flight goes on unchanged
            self._event(
                "link",
                f"no gap in the vehicle's clock ({gap:.2f} s): this host stalled, not the link",
                level=logging.WARNING,
            )
            self._set_state(resumed, "host stall, not a link loss")
            return
        self.outcome.link_losses.append((self._last_sample.state.time_s, gap))
        self._link_back_at = self._last_sample.state.time_s
        self._event("link", f"telemetry back after {gap:.2f} s", level=logging.WARNING)
        status = self.decoder.status
        why = f"link back after {gap:.1f} s"
        if status is not None and status.custom_mode == self.watchdog_mode and resumed is not FlightState.LANDING:
            self._begin_landing(f"{why}: the autopilot's watchdog had switched to {status.mode}")
        elif status is not None and status.custom_mode == MODE_LAND:
            if self.outcome.land_requested_time_s is None:
                self.outcome.land_requested_time_s = self._vehicle_time()
            self._set_state(FlightState.LANDING, f"{why}, vehicle in LAND")
        elif status is None or not status.guided:
            self._set_state(FlightState.YIELDED, f"{why} in {status.mode if status else 'unknown mode'}")
        elif resumed is FlightState.TAKEOFF:
            self._set_state(FlightState.TAKEOFF, why)
        elif resumed is FlightState.TRACKING and gap <= self.link_cfg.resume_s:
            # from the vehicle as the link finds it, never from stale integrals
            self._join(self._last_sample, self._last_sample.state.time_s - self._mission_t0)
            self._set_state(resumed, f"{why}: re-engaged from the vehicle's state")
        elif resumed is FlightState.LANDING:
            self._restart_controller(self._last_sample, self._hold_ref)
            self._set_state(resumed, f"{why}: controller restarted")
        else:
            self._begin_landing(f"link lost for {gap:.1f} s (> {self.link_cfg.resume_s:g} s)")
            self._restart_controller(self._last_sample, self._hold_ref)

    # --- per tick (transactions, timeouts) ------------------------------------------------

    def _on_tick(self) -> None:
        now = self.vehicle.now()
        if self.state is FlightState.WAITING_HEALTHY and self.policy == "auto":
            if now - self._state_since > self.sup.healthy_timeout_s:
                self._finish(
                    False,
                    f"vehicle not healthy after {self.sup.healthy_timeout_s:g} s: {self._healthy()[1]}",
                    error="not healthy",
                )
        elif self.state is FlightState.ENGAGING:
            self._engaging(now)
        watched = self.state in (FlightState.TAKEOFF, FlightState.TRACKING) or (
            self.state is FlightState.LANDING and not self._land_accepted()
        )  # still holding the vehicle
        if watched:
            if self._last_sample_at is not None and now - self._last_sample_at > self.link_cfg.timeout_s:
                self._lost_from = self.state
                self._set_state(
                    FlightState.LINK_LOST, f"no valid telemetry for {self.link_cfg.timeout_s:g} s: not commanding"
                )
        if self.state is FlightState.LANDING and self._land_tx is not None:
            self._landing_tx(now)
        if self._disarm_tx is not None and not self._disarm_tx.pending:
            self._disarm_result()

    def _landing_tx(self, now: float) -> None:
        tx = self._land_tx
        if tx.status is TxStatus.DONE:
            self._land_tx = None
            if self.outcome.land_confirmed_time_s is None:
                self.outcome.land_confirmed_time_s = self._vehicle_time()
                self._event("land", "LAND confirmed by HEARTBEAT")
            return
        if tx.status is TxStatus.FAILED:
            if self._land_retry_at is None:
                self.outcome.land_request_failures += 1
                self._event(
                    "land",
                    f"LAND NOT CONFIRMED ({self.outcome.land_request_failures}): {tx.error}; re-trying",
                    "CRITICAL",
                    logging.CRITICAL,
                )
                self._land_retry_at = now + self.link_cfg.land_retry_s
            elif now >= self._land_retry_at:
                self._land_retry_at = None
                self._land_tx = self.vehicle.set_mode(MODE_LAND)

    def _engaging(self, now: float) -> None:
        tx = self._tx
        if self._retry_at is not None:
            if now >= self._retry_at:
                self._retry_at = None
                self._tx = self.vehicle.arm()
            return
        if tx is None or tx.pending:
            return
        if tx.status is TxStatus.FAILED:
            if self._engage_step == "arm" and now - self._engage_started < self.sup.healthy_timeout_s:
                log.info("arming refused (%s); re-trying in %g s", tx.error, self.sup.arm_retry_s)
                self._retry_at = now + self.sup.arm_retry_s
                return
            self._finish(False, f"engage failed: {tx.error}", error=tx.error)
            return
        if self._engage_step == "mode":
            self._engage_step, self._tx = "arm", self.vehicle.arm()
        elif self._engage_step == "arm":
            self._engage_step, self._tx = "takeoff", self.vehicle.takeoff(self.mission.altitude_m)
        elif self._engage_step == "takeoff":
            self._engage_step, self._tx = None, None
            self._takeoff_t0 = self._vehicle_time()
            self._set_state(FlightState.TAKEOFF, f"climbing to {self.mission.altitude_m:g} m")

    def _disarm_result(self) -> None:
        tx, self._disarm_tx = self._disarm_tx, None
        if tx.status is TxStatus.FAILED and "forced" not in tx.description:
            self._event("land", f"disarm refused ({tx.error}); forcing", "WARNING", logging.WARNING)
            self._disarm_tx = self.vehicle.disarm(force=True)
        elif tx.status is TxStatus.FAILED:
            self._finish(True, f"landed, still armed: forced disarm failed ({tx.error})")
