"""LINK_LOST: no accepted sample for ``link.timeout_s``; nothing is sent.

ArduCopter's GUID_TIMEOUT then levels the vehicle (or the companion watchdog brakes it,
docs/arducopter.md#companion-watchdog). Nothing is requested while the link is down: the
companion cannot see a pilot who took over meanwhile, and must not override them. Back
within ``link.resume_s`` (vehicle time, from time_boot_ms) and still GUIDED, the state lost
from resumes (TRACKING re-joins the mission from the current state); longer, LAND.
"""

from __future__ import annotations

import logging
import math

from stwind_companion.app.states.base import FlightState, SupervisorState
from stwind_companion.app.states.landing import Landing
from stwind_companion.app.states.yielded import Yielded
from stwind_companion.mavlink.telemetry import MODE_LAND

RESUMABLE = (FlightState.TAKEOFF, FlightState.TRACKING, FlightState.LANDING)


class LinkLost(SupervisorState):
    name = FlightState.LINK_LOST

    def __init__(self, sup, lost_from: SupervisorState):
        super().__init__(sup)
        self.lost_from = lost_from
        """The state the link was lost in (TAKEOFF, TRACKING or LANDING), resumed as it was."""

    def on_heartbeat(self, status):
        if status.guided:
            return
        # Heartbeats without position (e.g. the EKF lost it): the autopilot or the pilot
        # changed mode meanwhile; the companion follows, it does not fight it.
        sup = self.sup
        if status.custom_mode == MODE_LAND:
            t = sup.vehicle_time_s
            sup.outcome.land_requested_time_s = sup.outcome.land_requested_time_s or t
            sup.outcome.land_confirmed_time_s = sup.outcome.land_confirmed_time_s or t
            sup.transition(landing_in_land(sup, self.lost_from), "no position telemetry; the autopilot is in LAND")
        elif sup.watchdog_braked(status):
            sup.begin_landing(f"the autopilot's watchdog switched to {status.mode} during the link loss")
        else:
            sup.yield_to_pilot(status)

    def check_gap(self, gap_s):
        self.sup.telemetry_back(self.lost_from, gap_s if gap_s is not None else math.inf)

    def cancel_requests(self, reason):
        self.lost_from.cancel_requests(reason)


def landing_in_land(sup, resumed: SupervisorState) -> Landing:
    """LANDING for a vehicle found in LAND: the landing lost, or one that requests nothing."""
    return resumed if isinstance(resumed, Landing) else Landing(sup, sup.hold_reference(), request=False)


def link_back(sup, resumed: SupervisorState, gap_s: float) -> None:
    """Telemetry is back after ``gap_s`` s of vehicle time in ``resumed``: resume, yield or land."""
    cfg = sup.link_cfg
    if gap_s <= cfg.timeout_s and resumed.name in RESUMABLE:
        # the vehicle's clock shows no gap: this host (or the simulator) stalled, the
        # link did not; the vehicle flew the last setpoint throughout, so the
        # controller's state is still its own and the flight goes on unchanged
        sup.event(
            "link",
            f"no gap in the vehicle's clock ({gap_s:.2f} s): this host stalled, not the link",
            level=logging.WARNING,
        )
        sup.transition(resumed, "host stall, not a link loss")
        return
    sample = sup.last_sample
    sup.outcome.link_losses.append((sample.state.time_s, gap_s))
    sup.link_back_at_s = sample.state.time_s
    sup.event("link", f"telemetry back after {gap_s:.2f} s", level=logging.WARNING)
    status = sup.decoder.status
    why = f"link back after {gap_s:.1f} s"
    if status is not None and status.custom_mode == sup.watchdog_mode and resumed.name is not FlightState.LANDING:
        sup.begin_landing(f"{why}: the autopilot's watchdog had switched to {status.mode}")
    elif status is not None and status.custom_mode == MODE_LAND:
        if sup.outcome.land_requested_time_s is None:
            sup.outcome.land_requested_time_s = sup.vehicle_time_s
        sup.transition(landing_in_land(sup, resumed), f"{why}, vehicle in LAND")
    elif status is None or not status.guided:
        sup.transition(Yielded(sup), f"{why} in {status.mode if status else 'unknown mode'}")
    elif resumed.name is FlightState.TAKEOFF:
        sup.transition(resumed, why)
    elif resumed.name is FlightState.TRACKING and gap_s <= cfg.resume_s:
        # from the vehicle as the link finds it, never from stale integrals
        sup.flown.join(sample, sample.state.time_s - sup.flown.t0_s)
        sup.transition(resumed, f"{why}: re-engaged from the vehicle's state")
    elif isinstance(resumed, Landing):
        sup.flown.restart_controller(sample, resumed.hold_ref)
        sup.transition(resumed, f"{why}: controller restarted")
    else:
        landing = sup.begin_landing(f"link lost for {gap_s:.1f} s (> {cfg.resume_s:g} s)")
        sup.flown.restart_controller(sample, landing.hold_ref)
