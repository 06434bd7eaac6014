"""The companion's supervisor: the flight's state machine around the outer loop (docs/method.md#engagement).

States (each change is logged, written to the flight's events and sent as STATUSTEXT):

    CONNECTING -> WAITING_HEALTHY -> ENGAGING -> TAKEOFF -> TRACKING -> LANDING -> DONE
                                        (auto only)              plus LINK_LOST, YIELDED

One class per state in :mod:`stwind_companion.app.states`, as ArduCopter has one
``mode_*.cpp`` per mode: ``startup.py`` (WAITING_HEALTHY, ENGAGING), ``flight.py``
(TAKEOFF, TRACKING), ``landing.py`` (LANDING, touchdown), ``link_lost.py`` (LINK_LOST,
the telemetry's return), ``yielded.py`` (a pilot's mode); the contract is ``base.py``.

:class:`Supervisor` is their context. It owns what they share (vehicle link, controller,
wind monitor and thrust scale, alarm, the mission as flown, the
:class:`~stwind_companion.app.recording.Recorder`, the outcome), does on each sample what
every state needs (EKF reset shift, estimates, wind alarm, latency probes, logs) and
hands the rest to the current state; :meth:`Supervisor.transition` is the one way to
change state. The wind estimate and thrust scale run in every armed state, also while the
autopilot flies itself, so the wind alarm (docs/method.md#wind-alarm: a STATUSTEXT once
per warning episode, a CRITICAL one naming the force at the alarm, then LAND if the
companion flies) works there too. A disarm in flight ends the flight.

Hooks for the service wrapper (:mod:`stwind_companion.service`): ``state_callbacks`` (called with old state,
new state, reason), ``cycle_callbacks`` (once per accepted sample: a watchdog ping),
:meth:`request_landing` and :meth:`abort` for a clean shutdown.
"""

from __future__ import annotations

import logging
import math

from stwind_companion.alarm import AlarmLevel, WindAlarm
from stwind_companion.app.estimation import FlownEstimates, ThrustScale, WindMonitor
from stwind_companion.app.link_guard import LinkGuard
from stwind_companion.app.recording import Recorder
from stwind_companion.app.reference import FlownMission
from stwind_companion.app.states import (
    FLYING_STATES,
    Connecting,
    Done,
    FlightOutcome,
    FlightState,
    Landing,
    LinkLost,
    Touchdown,
    Tracking,
    WaitingHealthy,
    Yielded,
    link_back,
)
from stwind_companion.control.types import Reference
from stwind_companion.mavlink.commands import OptionalParamRead
from stwind_companion.mavlink.setpoint import SetpointEncoder, SetpointError
from stwind_companion.mavlink.vehicle import land_capacity_n

log = logging.getLogger(__name__)

CAPACITY_MARGIN = 0.75
"""docs/method.md#wind-alarm: warn when the alarm level exceeds this fraction of m g tan(ANGLE_MAX)."""

WATCHDOG_GRACE_S = 2.0
"""After a link loss, how long (vehicle s) a switch to the watchdog's mode is still taken
for the watchdog's (its heartbeat may follow the first telemetry)."""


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
        self.vehicle = vehicle
        self.decoder = vehicle.decoder
        self.ctl = controller
        self.mission = mission
        self.sup_cfg = config.supervisor
        self.policy = self.sup_cfg.engage
        self.link_cfg = config.link
        self.link_guard = LinkGuard(config.link, vehicle)
        self.compensate_latency = config.controller.latency_compensation == "measured"
        self.thrust = ThrustScale(config, hover_throttle)
        self.encoder = SetpointEncoder.from_config(config, self.thrust.mapping)
        self.monitor = WindMonitor(config)
        self.estimates = FlownEstimates(self.decoder, self.encoder, self.thrust, self.monitor)
        self.alarm = WindAlarm.from_config(config, autopilot_angle_max_rad)
        self.outcome = FlightOutcome()
        self.recorder = Recorder(config, vehicle, controller, self.alarm, self.thrust, self.monitor, flight_log)
        self.flown = FlownMission(config, mission, controller, self.estimates)
        self.touchdown = Touchdown(self)
        self.current = Connecting(self)
        self.state_callbacks: list = []
        self.cycle_callbacks: list = []
        self.last_sample = None
        self.last_ref: Reference | None = None  # flown on the previous sample
        self.link_back_at_s: float | None = None  # vehicle time of the last link loss's end
        self.reengage_refused = False  # said once: no re-engagement after a wind alarm
        self._ground = None  # (x, y, z) NED of the ground, tracked while disarmed
        self._last_setpoint = None  # sent on the previous sample
        self._armed_seen = False
        self._watchdog_read = None  # OptionalParamRead of STW_WD_MODE, while it is out
        self._check_capacity(autopilot_angle_max_rad)

    # --- public ------------------------------------------------------------------------

    @property
    def state(self) -> FlightState:
        return self.current.name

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
        return self.last_sample.state.time_s if self.last_sample else self.decoder.time_boot_s

    @property
    def mission_start_s(self) -> float | None:
        """Vehicle time (s since boot) the current mission started; None before."""
        return self.flown.t0_s if self.flown.traj is not None else None

    @property
    def reference_trajectory(self):
        """The mission as flown, joined from the vehicle's state at the last engagement
        (mission time; before any EKF reset shift); None before the first."""
        return self.flown.traj

    def start(self) -> None:
        """Connection set up (streams, parameters): start waiting for a healthy vehicle."""
        self.transition(WaitingHealthy(self), "connected")
        if self.watchdog_mode is not None:
            self._announce_watchdog()

    def request_landing(self, reason: str) -> None:
        """Land now if the companion is in control (e.g. the service is stopping)."""
        if self.state in (FlightState.TAKEOFF, FlightState.TRACKING, FlightState.LINK_LOST):
            self.begin_landing(reason)

    def abort(self, reason: str) -> None:
        """Stop commanding and end (the autopilot keeps its mode: GUID_TIMEOUT levels it)."""
        if not self.done:
            self.finish(False, reason, error=reason)

    def step(self, sample) -> None:
        if self.done:
            return
        self._on_heartbeat()
        if sample is not None:
            self._on_sample(sample)
        now = self.vehicle.now()
        self._each_entered(lambda state: state.on_tick(now))
        self.touchdown.poll()

    def status_line(self) -> str:
        tracked = self.last_ref if self.state is FlightState.TRACKING else None
        return self.recorder.status_line(self.state, self.last_sample, tracked)

    # --- for the states -----------------------------------------------------------------

    def transition(self, new, reason: str) -> None:
        """Make ``new`` (a state object) the current state; a no-op if it already is."""
        old = self.current
        if new is old:
            return
        self.current = new
        new.since_s = self.vehicle.now()
        t = self.vehicle_time_s
        self.outcome.transitions.append((t, old.name.value, new.name.value, reason))
        level = logging.WARNING if new.name in (FlightState.LINK_LOST, FlightState.YIELDED) else logging.INFO
        log.log(level, "%s -> %s: %s", old.name.value, new.name.value, reason)
        self.recorder.event(t, "state", f"{old.name.value} -> {new.name.value}: {reason}")
        severity = "WARNING" if level == logging.WARNING else "NOTICE" if new.name is FlightState.DONE else "INFO"
        self.vehicle.send_statustext(severity, f"STW {new.name.value}: {reason}")
        for cb in self.state_callbacks:
            cb(old.name, new.name, reason)
        old.exit()
        new.enter()

    def event(self, kind: str, text: str, severity: str | None = None, level=logging.INFO) -> None:
        """Logged, written to events.csv and, with a ``severity``, sent as STATUSTEXT."""
        log.log(level, "%s", text)
        self.recorder.event(self.vehicle_time_s, kind, text)
        if severity:
            self.vehicle.send_statustext(severity, text)

    def finish(self, ok: bool, reason: str, error: str | None = None) -> None:
        self.outcome.ok = ok
        self.outcome.reason = reason
        self.outcome.error = error
        self.outcome.warnings = self.alarm.warning_episodes
        self.transition(Done(self), reason)

    def engage(self, sample, origin_ned, reason: str) -> None:
        """Fly the mission from ``origin_ned`` (m, NED), starting now from the vehicle's state."""
        self.flown.start(origin_ned, sample.state.yaw, sample.state.time_s)
        self.flown.join(sample, 0.0)
        self.transition(Tracking(self), f"{reason}; flying {self.mission.name} ({self.flown.duration_s:g} s)")

    def hold_reference(self) -> Reference:
        """Where to hold until LAND takes: the last reference flown, else the vehicle's position."""
        s, last = self.last_sample, self.last_ref
        if last is not None:
            return Reference(tuple(last.position_ned), yaw=last.yaw)
        return Reference(tuple(s.state.position_ned), yaw=s.state.yaw) if s else Reference((0.0, 0.0, 0.0))

    def begin_landing(self, reason: str) -> Landing:
        landing = Landing(self, self.hold_reference())
        self.outcome.land_requested_time_s = self.vehicle_time_s
        self.transition(landing, reason)
        return landing

    def yield_to_pilot(self, status) -> None:
        """No re-sent LAND, arm or take-off may reach a vehicle the pilot has taken over."""
        reason = f"pilot selected {status.mode}"
        self.current.cancel_requests(reason)
        self.touchdown.cancel(reason)
        self.transition(Yielded(self), f"mode is {status.mode}: pilot in control, companion not commanding")

    def watch_link(self, now_s: float) -> bool:
        """While the companion holds the vehicle: no accepted sample for ``link.timeout_s``
        (companion clock ``now_s``) is LINK_LOST; whether it was."""
        if not self.link_guard.silent(now_s):
            return False
        self.transition(
            LinkLost(self, self.current), f"no valid telemetry for {self.link_cfg.timeout_s:g} s: not commanding"
        )
        return True

    def telemetry_back(self, resumed, gap_s: float) -> None:
        """Telemetry is back after ``gap_s`` (vehicle s) in state ``resumed`` (states/link_lost.py)."""
        link_back(self, resumed, gap_s)

    def watchdog_braked(self, status) -> bool:
        """The mode is the companion watchdog's and our setpoints had stopped (a link loss in
        progress or just over): the autopilot braked for us, no pilot chose it."""
        if self.watchdog_mode is None or status.custom_mode != self.watchdog_mode:
            return False
        recent = self.link_back_at_s is not None and self.vehicle_time_s - self.link_back_at_s <= WATCHDOG_GRACE_S
        return self.state is FlightState.LINK_LOST or recent

    def read_watchdog_mode(self) -> None:
        """Ask for STW_WD_MODE once the vehicle is healthy (if connect found none: the
        script's parameters appear seconds after the autopilot boots, and SITL's clock
        starts with our connection); no answer means no script."""
        self._watchdog_read = self.vehicle.submit(OptionalParamRead("STW_WD_MODE", self.config.mavlink.param_timeout_s))

    @property
    def ground_z_m(self) -> float:
        return self._ground[2] if self._ground is not None else 0.0  # NED (m); 0 before it was seen

    def altitude(self, state) -> float:
        return self.ground_z_m - state.position_ned[2]

    def command(self, sample, ref: Reference):
        """One outer-loop cycle; the setpoint sent, or None when nothing could be sent."""
        status = self.decoder.status
        if status is None or not status.guided:
            return None  # never command outside GUIDED / GUIDED_NOGPS
        cmd = self.ctl.update(sample.state, ref, sample.dt_s or 0.0)
        try:
            setpoint = self.encoder.encode(cmd)
        except SetpointError as exc:
            self.event("control", f"command not sent: {exc}; controller reset", level=logging.ERROR)
            self.ctl.reset()
            return None
        self.vehicle.send_setpoint(setpoint, int(round(sample.state.time_s * 1000.0)))
        self._last_setpoint = setpoint
        return setpoint

    # --- every step ---------------------------------------------------------------------

    def _each_entered(self, call):
        """``call(state)`` on the current state, then on each state it entered (states/base.py);
        the last one's result."""
        state = self.current
        result = call(state)
        while self.current is not state and not self.done:
            state = self.current
            result = call(state)
        return result

    def _on_heartbeat(self) -> None:
        status = self.decoder.status
        if status is None:
            return
        if status.armed:
            self._armed_seen = True
        elif self._armed_seen and (self.state in FLYING_STATES or self.state is FlightState.ENGAGING):
            self._disarmed()
            return
        self.current.on_heartbeat(status)

    def _disarmed(self) -> None:
        touched = self.outcome.touchdown_time_s is not None
        if touched or self.state in (FlightState.LANDING, FlightState.YIELDED):
            self.outcome.landed_disarmed = True
            self.finish(True, "landed and disarmed" if touched else "disarmed by the autopilot")
        else:
            self.finish(False, f"vehicle disarmed in {self.state.value}", error="disarmed in flight")

    def _on_sample(self, sample) -> None:
        state = sample.state
        status = self.decoder.status
        armed = status is not None and status.armed
        if any(sample.position_reset_ned):
            self.flown.shift(sample.position_reset_ned)
            if self._ground is not None:
                self._ground = tuple(a + b for a, b in zip(self._ground, sample.position_reset_ned))
            self.event(
                "telemetry",
                "EKF position reset of ({:.2f}, {:.2f}, {:.2f}) m: reference shifted".format(
                    *sample.position_reset_ned
                ),
                "WARNING",
                logging.WARNING,
            )
        if not armed:
            self._ground = state.position_ned
        self.link_guard.last_sample_at = sample.received_at
        self.last_sample = sample
        # Estimates first: they use the thrust applied over the step that just ended.
        last_sp, self._last_setpoint = self._last_setpoint, None
        airborne = self.altitude(state) > self.sup_cfg.airborne_altitude_m
        force = self.estimates.update(state, sample.dt_s, armed, airborne, last_sp)
        finished = self.done  # a heartbeat's disarm: this sample is still logged
        self.current.check_gap(sample.dt_s)
        if self.done and not finished:
            return
        if self.compensate_latency and self.decoder.latency.median_s is not None:
            self.ctl.latency_s = self.decoder.latency.median_s
        if self._watchdog_read is not None and not self._watchdog_read.pending:
            self._watchdog_answered()
        if self.state in FLYING_STATES:
            self._update_alarm(state.time_s, force)
        self.current.check_latency(state.time_s)
        ref, setpoint = self._each_entered(lambda s: s.on_sample(sample, force))
        self.last_ref = ref
        self.link_guard.probe(state.time_s)
        self.recorder.publish(state, force)
        self.recorder.row(self.state, sample, ref, setpoint, force)
        for cb in self.cycle_callbacks:
            cb()

    def _update_alarm(self, t: float, force) -> None:
        event = self.alarm.update(t, force)
        if event is None:
            return
        if event.level is AlarmLevel.WARNING:
            self.event("wind", event.message(), "WARNING", logging.WARNING)
            return
        self.outcome.alarm_time_s = t
        self.event("wind", event.message(), "CRITICAL", logging.CRITICAL)
        self.current.on_wind_alarm(event.force_n)

    # --- companion watchdog, capacity ---------------------------------------------------

    def _announce_watchdog(self) -> None:
        self.event("watchdog", f"companion watchdog on the autopilot: mode {self.watchdog_mode} when setpoints stop")

    def _watchdog_answered(self) -> None:
        tx, self._watchdog_read = self._watchdog_read, None
        if tx.value is not None:
            self.watchdog_mode = int(tx.value)
            self._announce_watchdog()

    def _check_capacity(self, angle_max_rad: float | None) -> None:
        if angle_max_rad is None:
            log.warning("autopilot ANGLE_MAX unknown: cannot check the alarm level against its LAND capacity")
            return
        capacity = land_capacity_n(self.config.vehicle.mass_kg, angle_max_rad)
        if self.alarm.alarm_force_n > CAPACITY_MARGIN * capacity:
            self.event(
                "config",
                f"wind alarm {self.alarm.alarm_force_n:.3g} N above 75% of the LAND capacity "
                f"{capacity:.1f} N (ANGLE_MAX {math.degrees(angle_max_rad):.0f} deg)",
                "WARNING",
                logging.WARNING,
            )


__all__ = ["CAPACITY_MARGIN", "FLYING_STATES", "FlightOutcome", "FlightState", "Supervisor"]
