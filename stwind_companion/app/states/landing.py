"""LANDING, and the touchdown it (or a pilot's landing) ends with.

MAV_CMD_DO_SET_MODE LAND, confirmed from HEARTBEAT.custom_mode, re-tried and escalated
(CRITICAL, re-requested every ``link.land_retry_s``) while it does not take; until it does,
the companion keeps the vehicle holding its last reference. Touchdown is detected from
telemetry; if the autopilot has not disarmed ``disarm_wait_s`` later (its land detector
needs a small lean, docs/arducopter.md#land-and-the-land-detector), "landed, still armed"
is reported, and the companion disarms only if ``disarm_on_touchdown``.
"""

from __future__ import annotations

import logging

from stwind_companion.app.states.base import FlightState, SupervisorState
from stwind_companion.mavlink.commands import TxStatus
from stwind_companion.mavlink.telemetry import MODE_LAND


class Landing(SupervisorState):
    name = FlightState.LANDING

    def __init__(self, sup, hold_ref, request: bool = True):
        super().__init__(sup)
        self.hold_ref = hold_ref
        """Flown until the autopilot accepts LAND (the last reference, or where the vehicle was)."""
        self.request = request
        """Request LAND on entering (False: the autopilot is in LAND already)."""
        self.land_tx = None
        self.retry_at_s: float | None = None

    def enter(self):
        if self.request:
            self.request = False
            self.land_tx = self.sup.vehicle.set_mode(MODE_LAND)

    def accepted(self) -> bool:
        """The autopilot took LAND: confirmed by a heartbeat, or ACKed and being confirmed."""
        tx = self.land_tx
        return self.sup.outcome.land_confirmed_time_s is not None or (tx is not None and tx.acked and tx.pending)

    def confirm(self) -> None:
        outcome = self.sup.outcome
        if outcome.land_confirmed_time_s is None:
            outcome.land_confirmed_time_s = self.sup.vehicle_time_s
            self.sup.event("land", "LAND confirmed by HEARTBEAT")

    def on_heartbeat(self, status):
        if status.guided:
            return
        if status.custom_mode == MODE_LAND:
            self.confirm()
        elif not (status.custom_mode == self.sup.watchdog_mode and self.land_tx is not None):
            self.sup.yield_to_pilot(status)  # else: braked by the watchdog, our LAND on its way

    def check_gap(self, gap_s):
        if gap_s is not None and gap_s > self.sup.link_cfg.timeout_s:
            self.sup.telemetry_back(self, gap_s)

    def on_sample(self, sample, force_n):
        # Until the autopilot accepts LAND the companion keeps the vehicle where it is;
        # after the ACK the mode has changed (the heartbeat confirms it later).
        ref = setpoint = None
        if not self.accepted():
            setpoint = self.sup.command(sample, self.hold_ref)
            ref = self.hold_ref if setpoint is not None else None
        self.sup.touchdown.update(sample)
        return ref, setpoint

    def on_tick(self, now_s):
        if not self.accepted() and self.sup.watch_link(now_s):
            return  # still holding the vehicle: its telemetry stopped
        if self.land_tx is not None:
            self._land_request(now_s)

    def cancel_requests(self, reason):
        if self.land_tx is not None:
            self.land_tx.cancel(reason)
        self.land_tx = self.retry_at_s = None

    def _land_request(self, now_s: float) -> None:
        sup, tx = self.sup, self.land_tx
        if tx.status is TxStatus.DONE:
            self.land_tx = None
            self.confirm()
            return
        if tx.status is TxStatus.FAILED:
            if self.retry_at_s is None:
                sup.outcome.land_request_failures += 1
                sup.event(
                    "land",
                    f"LAND NOT CONFIRMED ({sup.outcome.land_request_failures}): {tx.error}; re-trying",
                    "CRITICAL",
                    logging.CRITICAL,
                )
                self.retry_at_s = now_s + sup.link_cfg.land_retry_s
            elif now_s >= self.retry_at_s:
                self.retry_at_s = None
                self.land_tx = sup.vehicle.set_mode(MODE_LAND)


class Touchdown:
    """Touchdown from telemetry and a disarm that does not follow (LANDING and YIELDED share
    it: a pilot may take over a landing, or land themselves)."""

    def __init__(self, sup):
        self.sup = sup
        self.low_since_s: float | None = None
        """Vehicle time the vehicle came low and still; None while it is not."""
        self.disarm_tx = None

    def update(self, sample) -> None:
        sup, state = self.sup, sample.state
        cfg, outcome = sup.sup_cfg, sup.outcome
        if outcome.touchdown_time_s is None:
            low = sup.altitude(state) < cfg.touchdown_altitude_m
            still = abs(state.velocity_ned[2]) < cfg.touchdown_speed_m_s
            if not (low and still):
                self.low_since_s = None
                return
            if self.low_since_s is None:
                self.low_since_s = state.time_s
            if state.time_s - self.low_since_s < cfg.touchdown_hold_s:
                return
            outcome.touchdown_time_s = state.time_s
            sup.event(
                "land",
                f"touchdown at t={state.time_s:.1f} s, {sup.altitude(state):.2f} m above take-off ground",
                "INFO",
            )
        status = sup.decoder.status
        if status is None or not status.armed:
            return  # the supervisor finishes on the disarm
        waited = state.time_s - outcome.touchdown_time_s
        if waited < cfg.disarm_wait_s or outcome.landed_still_armed:
            return
        outcome.landed_still_armed = True
        sup.event(
            "land",
            f"landed, still armed ({waited:.1f} s after touchdown): the autopilot's land detector did not fire",
            "CRITICAL",
            logging.ERROR,
        )
        if cfg.disarm_on_touchdown:
            self.disarm_tx = sup.vehicle.disarm()
        else:
            sup.finish(True, "landed, still armed: disarm from the RC or ground station")

    def poll(self) -> None:
        """Every tick: a refused disarm is forced once, a failed forced one ends the flight."""
        tx = self.disarm_tx
        if tx is None or tx.pending:
            return
        self.disarm_tx = None
        if tx.status is TxStatus.FAILED and "forced" not in tx.description:
            self.sup.event("land", f"disarm refused ({tx.error}); forcing", "WARNING", logging.WARNING)
            self.disarm_tx = self.sup.vehicle.disarm(force=True)
        elif tx.status is TxStatus.FAILED:
            self.sup.finish(True, f"landed, still armed: forced disarm failed ({tx.error})")

    def cancel(self, reason: str) -> None:
        if self.disarm_tx is not None:
            self.disarm_tx.cancel(reason)
        self.disarm_tx = None
