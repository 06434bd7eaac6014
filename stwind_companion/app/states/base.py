"""The contract of a flight state, as ArduCopter's ``Mode`` (ArduCopter/mode.h) is a mode's.

One class per :class:`FlightState`; the :class:`~stwind_companion.app.supervisor.Supervisor`
is the context that owns the shared pieces and calls the current state. The life cycle:

- made by whoever decides the transition, with the data it starts from (a take-off's start
  time, a landing's held reference), then handed to ``Supervisor.transition``, the one way
  to change state: it logs the change, writes it to events.csv, sends it as STATUSTEXT,
  calls the state callbacks, then the old state's :meth:`~SupervisorState.exit` and the new
  one's :meth:`~SupervisorState.enter`;
- a state resumed after LINK_LOST is the same instance, so its data survive the loss, and
  ``enter`` runs again;
- per ``Supervisor.step``: :meth:`~SupervisorState.on_heartbeat` with the newest
  HEARTBEAT's status, then for an accepted sample :meth:`~SupervisorState.check_gap`
  and :meth:`~SupervisorState.check_latency` (before the sample is flown) and
  :meth:`~SupervisorState.on_sample`, then
  :meth:`~SupervisorState.on_tick`. A state entered during ``on_sample`` or ``on_tick``
  gets the same sample or tick at once (a take-off that reaches its altitude flies its
  first TRACKING cycle on that sample, a mission that ends holds in LANDING on it).

A state reads and calls the supervisor (``self.sup``): the configuration, ``vehicle``,
``decoder``, ``ctl``, ``monitor``, ``alarm``, ``outcome``, ``flown`` (the mission as flown),
``recorder``, ``touchdown``, and its helpers (``transition``, ``begin_landing``,
``yield_to_pilot``, ``engage``, ``command``, ``event``, ``finish``, ...). ``on_sample``
returns the cycle's :data:`Cycle`: the reference flown and the setpoint sent, for cycles.csv.
"""

from __future__ import annotations

import enum
import logging
from dataclasses import dataclass, field

from stwind_companion.control.types import Reference
from stwind_companion.mavlink.setpoint import AttitudeSetpoint

log = logging.getLogger("stwind_companion.app.supervisor")
"""The supervisor's logger, shared by its states: one name for the flight's lines."""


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


Cycle = tuple[Reference | None, AttitudeSetpoint | None]
"""One sample's reference flown and setpoint sent (None: none)."""

NO_CYCLE: Cycle = (None, None)


class SupervisorState:
    """Base: every hook does nothing; a state overrides those it acts on."""

    name: FlightState

    def __init__(self, sup):
        self.sup = sup
        self.since_s = sup.vehicle.now()
        """Companion clock (s) at the last entry; set again by ``Supervisor.transition``."""

    def enter(self) -> None:
        """Now the current state (after the change was announced)."""

    def exit(self) -> None:
        """No longer the current state (before the next one's ``enter``)."""

    def on_heartbeat(self, status) -> None:
        """The newest HEARTBEAT's :class:`~stwind_companion.mavlink.telemetry.VehicleStatus`
        (armed; a disarm that ends the flight is the supervisor's, before this)."""

    def check_gap(self, gap_s: float | None) -> None:
        """An accepted sample ``gap_s`` (vehicle s) after the previous one, before it is flown:
        where telemetry coming back is judged."""

    def check_latency(self, time_s: float) -> None:
        """After the estimates and the wind alarm, before the sample at ``time_s`` (vehicle s)
        is flown: where the link latency is judged (not for a state entered on this sample)."""

    def on_sample(self, sample, force_n: tuple[float, float]) -> Cycle:
        """One accepted sample, with the wind force estimate (N, NED) on it."""
        return NO_CYCLE

    def on_tick(self, now_s: float) -> None:
        """Every step, sample or not, at companion clock ``now_s``: transactions, timeouts."""

    def on_wind_alarm(self, force_n: float) -> None:
        """The wind alarm fired at ``force_n`` (N) in a flying state."""

    def cancel_requests(self, reason: str) -> None:
        """The pilot took over: drop the state's own pending requests (arm, take-off, LAND)."""


class Connecting(SupervisorState):
    """Until :meth:`~stwind_companion.app.supervisor.Supervisor.start`: the connection is set
    up by :class:`~stwind_companion.app.runner.Flight` (streams, parameters)."""

    name = FlightState.CONNECTING


class Done(SupervisorState):
    """The flight is over (:attr:`~stwind_companion.app.supervisor.Supervisor.outcome` says how)."""

    name = FlightState.DONE
