"""``run`` as a service: notifications, safe stop, safe restart in flight.

:class:`ServiceRun` wraps one :class:`~stwind_companion.app.runner.Flight` and attaches
to the supervisor's hooks (state callbacks, the per-loop ``should_stop`` tick); it does
not fly anything itself.

- sd_notify (:mod:`~stwind_companion.service.notify`): READY=1 once connected and the
  streams are set up, STATUS= with each supervisor state change, WATCHDOG=1 from the
  loop (every turn asks :meth:`Notifier.watchdog_if_due`, so a hung loop stops the
  pings and systemd restarts the service), STOPPING=1 when the shutdown begins.
- Safe stop: SIGTERM or SIGINT while the companion is in control (armed, and the
  supervisor engaging, taking off, tracking, landing or without link) -> request
  ``service.exit_mode`` (LAND by default; BRAKE / LOITER), confirm it from
  HEARTBEAT.custom_mode within ``service.exit_confirm_timeout_s``, then end: exit
  status 0 if confirmed (or the vehicle disarmed meanwhile), 1 if not. A landing under
  way stays LAND. LAND goes through :meth:`Supervisor.request_landing`, which keeps the
  vehicle holding its position until the autopilot accepts; BRAKE / LOITER are one
  mode request while the supervisor keeps flying until the heartbeat shows the new
  mode (it then yields); refused (they need a position estimate), LAND is requested
  instead. With the pilot in control (YIELDED) or nothing flying, the
  companion just exits: it never changes a mode the pilot chose. A signal while still
  connecting (nothing commanded yet) ends the run at once.
- Safe restart: at start, a vehicle already armed, flying (HEARTBEAT system_status
  ACTIVE or worse: ArduCopter reports STANDBY whenever land_complete) and in GUIDED /
  GUIDED_NOGPS means the companion restarted mid-flight. It is never silently
  re-engaged: a CRITICAL STATUSTEXT, then ``service.on_restart_in_flight`` (LAND by
  default) is requested and confirmed. With ``on_guided`` engage the supervisor then
  waits for the pilot to select GUIDED again (an explicit choice); with ``auto`` (which
  would arm and take off again) the run ends. Not confirmed -> exit status 1, so
  systemd's Restart= tries again.
"""

from __future__ import annotations

import logging
import signal
from contextlib import contextmanager
from dataclasses import dataclass

from stwind_companion.app.runner import POLL_S
from stwind_companion.app.supervisor import FlightState
from stwind_companion.copter_modes import CopterMode
from stwind_companion.mavlink import MODE_LAND, Transaction, TxStatus, mode_name
from stwind_companion.service.notify import Notifier

log = logging.getLogger(__name__)

SERVICE_MODES = {name: CopterMode[name] for name in ("LAND", "BRAKE", "LOITER")}
"""ArduCopter custom modes a stop or a restart may request (docs/arducopter.md#modes-and-mode-changes)."""

MAV_STATE_ACTIVE = 4
"""HEARTBEAT.system_status: ACTIVE (4, flying), CRITICAL (5), EMERGENCY (6) are in the air."""

IN_CONTROL_STATES = (
    FlightState.ENGAGING,
    FlightState.TAKEOFF,
    FlightState.TRACKING,
    FlightState.LANDING,
    FlightState.LINK_LOST,
)
"""Supervisor states in which the companion (not the pilot) is responsible for the vehicle."""

STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT)


class StopRequested(Exception):
    """A stop signal arrived while connecting: nothing is commanded yet, end now."""


@dataclass
class StopRequest:
    """A stop in progress: which mode must show in a heartbeat newer than ``beats_at``."""

    reason: str
    mode: int | None  # None: the companion was not in control, nothing to request
    beats_at: int = 0
    deadline: float = 0.0  # VehicleClock time
    tx: Transaction | None = None  # our own mode request (None: the supervisor's LAND)
    fell_back: bool = False  # the exit mode was refused and LAND requested instead
    confirmed: bool = False
    finished: bool = False


class ServiceRun:
    """One ``run`` with systemd notifications and the stop / restart policies."""

    def __init__(self, config, flight, notifier: Notifier | None = None):
        self.config = config
        self.flight = flight
        self.settings = config.service
        self.notifier = notifier if notifier is not None else Notifier()
        self.stop: StopRequest | None = None
        self.restart_policy_applied: str | None = None
        self._signal: str | None = None
        self._connecting = False
        self._stopping_sent = False

    # --- public ------------------------------------------------------------------------

    def fly(self, on_status=None) -> int:
        """Connect (unless the flight already is), notify READY, apply the restart policy,
        supervise; the exit status."""
        with self._signal_handlers():
            try:
                return self._fly(on_status)
            except StopRequested as exc:
                log.warning("%s while connecting: exiting, nothing was commanded", exc)
                self._stopping(f"stopped while connecting ({exc})")
                return 0
            except Exception as exc:
                # Shown by `systemctl status` until the restart: why the service failed.
                self._stopping(f"failed: {exc}")
                raise
            finally:
                self._stopping(None)

    def request_stop(self, reason: str) -> None:
        """Begin a safe stop at the next loop turn (what SIGTERM does)."""
        if self._signal is None:
            self._signal = reason

    # --- phases ------------------------------------------------------------------------

    def _fly(self, on_status) -> int:
        flight = self.flight
        self._connecting = True
        try:
            if self._signal is not None:
                raise StopRequested(self._signal)
            info = flight.info if flight.supervisor is not None else flight.connect()
        finally:
            self._connecting = False
        flight.supervisor.state_callbacks.append(self._on_state)
        streams = ", ".join(f"{name} {result}" for name, result in info.streams.items())
        self.notifier.ready(f"connected to {flight.url}; streams: {streams}")
        self.notifier.watchdog()
        if self._restarted_in_flight():
            code = self._apply_restart_policy()
            if code is not None:
                return code
        outcome = flight.run(on_status=on_status, should_stop=self._tick)
        if self.stop is not None:
            self._update_stop()
            return 0 if self.stop.confirmed else 1
        return 0 if outcome.ok else 1

    def _stopping(self, text: str | None) -> None:
        """STOPPING=1, once per run."""
        if not self._stopping_sent:
            self._stopping_sent = True
            self.notifier.stopping(text)

    def _on_state(self, old, new, reason: str) -> None:
        self.notifier.status(f"{new.value}: {reason}")

    def _tick(self) -> bool:
        """Called by the flight loop after every step: watchdog, and True to end the run."""
        self.notifier.watchdog_if_due()
        if self._signal is not None and self.stop is None:
            self._begin_stop(self._signal)
        if self.stop is None:
            return False
        self._update_stop()
        if self.stop.finished:
            result = (
                "nothing to hand over"
                if self.stop.mode is None
                else (f"{mode_name(self.stop.mode)} {'confirmed' if self.stop.confirmed else 'NOT confirmed'}")
            )
            self.flight.supervisor.abort(f"service stopped ({self.stop.reason}): {result}")
        return self.stop.finished

    # --- stop ----------------------------------------------------------------------------

    def _in_control(self) -> bool:
        status = self.flight.vehicle.decoder.status
        return self.flight.supervisor.state in IN_CONTROL_STATES and status is not None and status.armed

    def _begin_stop(self, reason: str) -> None:
        sup, vehicle = self.flight.supervisor, self.flight.vehicle
        if not self._in_control():
            self.stop = StopRequest(reason, None, confirmed=True, finished=True)
            log.warning("%s: companion not in control (%s): exiting without a mode change", reason, sup.state.value)
            self._stopping(f"stopping ({reason}): not in control, no mode change")
            return
        landing = sup.state is FlightState.LANDING
        name = "LAND" if landing else self.settings.exit_mode
        self.stop = StopRequest(reason, SERVICE_MODES[name])
        text = f"STW stopping ({reason}): {'landing continues' if landing else name + ' requested'}"
        log.warning("%s", text)
        self._stopping(text)
        if landing:
            # The supervisor's own LAND request is under way (retried, escalated).
            self._arm_deadline()
        else:
            vehicle.send_statustext("WARNING", text)
            self._request(name)

    def _arm_deadline(self) -> None:
        vehicle = self.flight.vehicle
        self.stop.beats_at = vehicle.decoder.heartbeat_count
        self.stop.deadline = vehicle.now() + self.settings.exit_confirm_timeout_s

    def _request(self, name: str) -> None:
        """Ask for the mode: LAND through the supervisor (it holds position until accepted)."""
        sup = self.flight.supervisor
        self.stop.mode = SERVICE_MODES[name]
        self._arm_deadline()
        if name == "LAND" and sup.state in (FlightState.TAKEOFF, FlightState.TRACKING, FlightState.LINK_LOST):
            self.stop.tx = None
            sup.request_landing(f"service stopping ({self.stop.reason})")
        else:
            self.stop.tx = self.flight.vehicle.set_mode(self.stop.mode)

    def _update_stop(self) -> None:
        stop = self.stop
        if stop.finished:
            return
        vehicle = self.flight.vehicle
        status = vehicle.decoder.status
        if status is not None and status.count > stop.beats_at and status.custom_mode == stop.mode:
            stop.confirmed = stop.finished = True
            log.info("%s confirmed by HEARTBEAT: exiting", mode_name(stop.mode))
        elif status is not None and not status.armed:
            stop.confirmed = stop.finished = True
            log.info("vehicle disarmed while stopping: exiting")
        elif stop.tx is not None and stop.tx.status is TxStatus.FAILED and stop.mode != MODE_LAND:
            # BRAKE and LOITER need a position estimate; LAND does not: never leave the
            # vehicle in GUIDED without setpoints because the preferred mode was refused.
            text = f"STW {mode_name(stop.mode)} refused ({stop.tx.error}): LAND instead"
            log.error("%s", text)
            vehicle.send_statustext("WARNING", text)
            stop.fell_back = True
            self._request("LAND")
        elif vehicle.now() >= stop.deadline:
            stop.finished = True
            shown = status.mode if status is not None else "no heartbeat"
            text = (
                f"STW {mode_name(stop.mode)} NOT confirmed within {self.settings.exit_confirm_timeout_s:g} s "
                f"(vehicle in {shown}): exiting; take over manually"
            )
            log.critical("%s", text)
            vehicle.send_statustext("CRITICAL", text)

    # --- restart in flight ---------------------------------------------------------------

    def _restarted_in_flight(self) -> bool:
        status = self.flight.vehicle.decoder.status
        return status is not None and status.armed and status.guided and status.system_status >= MAV_STATE_ACTIVE

    def _apply_restart_policy(self) -> int | None:
        """Request the restart policy's mode; None to go on supervising, else the exit status."""
        vehicle, sup = self.flight.vehicle, self.flight.supervisor
        name = self.settings.on_restart_in_flight
        status = vehicle.decoder.status
        text = f"STW restarted in flight ({status.mode}, armed): {name} requested, not re-engaging"
        log.critical("%s", text)
        vehicle.send_statustext("CRITICAL", text)
        self.flight.flight_log.event(vehicle.decoder.time_boot_s, "service", text)
        self.notifier.status(text)
        tx = vehicle.set_mode(SERVICE_MODES[name])
        while tx.pending:
            vehicle.pump(POLL_S)
            self.notifier.watchdog_if_due()
        if tx.status is not TxStatus.DONE:
            failed = f"restarted in flight: {name} NOT confirmed ({tx.error}); exiting for a restart"
            vehicle.send_statustext("CRITICAL", f"STW {failed}")
            sup.abort(failed)
            return 1
        self.restart_policy_applied = name
        log.warning("restart in flight: %s confirmed by HEARTBEAT", name)
        self.flight.flight_log.event(vehicle.decoder.time_boot_s, "service", f"{name} confirmed by HEARTBEAT")
        if sup.policy == "auto" or self._signal is not None:
            sup.abort(f"restarted in flight: {name} confirmed; not re-engaging")
            return 0
        return None  # on_guided: wait for the pilot to select GUIDED again

    # --- signals -------------------------------------------------------------------------

    @contextmanager
    def _signal_handlers(self):
        previous = {}
        try:
            for sig in STOP_SIGNALS:
                previous[sig] = signal.signal(sig, self._on_signal)
        except ValueError:  # not the main thread (tests): request_stop() is the way in
            log.debug("signal handlers not installed: not in the main thread")
        try:
            yield
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _on_signal(self, signum, frame) -> None:
        name = signal.Signals(signum).name
        if self._signal is not None:
            log.warning("%s received: already stopping (%s)", name, self._signal)
            return
        self._signal = f"{name} received"
        if self._connecting:
            raise StopRequested(self._signal)


__all__ = ["SERVICE_MODES", "ServiceRun", "StopRequest", "StopRequested"]
