"""Before the companion flies: WAITING_HEALTHY and ENGAGING (docs/method.md#engagement).

WAITING_HEALTHY waits for a heartbeat, the EKF flags (``supervisor.ekf_required_flags``)
and a measured, low link latency. Engage policy ``auto``: then GUIDED, arm (re-tried while
pre-arm checks refuse) and NAV_TAKEOFF to the mission altitude (ENGAGING); ``on_guided``:
the pilot arms and flies, and the companion takes over when the pilot selects GUIDED in
the air, flying the mission from where the vehicle is.
"""

from __future__ import annotations

from stwind_companion.app.states.base import FlightState, SupervisorState, log
from stwind_companion.app.states.flight import Takeoff
from stwind_companion.mavlink.commands import TxStatus
from stwind_companion.mavlink.telemetry import MODE_GUIDED


class WaitingHealthy(SupervisorState):
    name = FlightState.WAITING_HEALTHY

    def __init__(self, sup):
        super().__init__(sup)
        self.watchdog_asked = False
        self.wait_reason: str | None = None  # logged once per change

    def healthy(self) -> tuple[bool, str]:
        """Whether the vehicle may be engaged, and why not."""
        sup = self.sup
        decoder = sup.decoder
        required = sup.sup_cfg.ekf_required_flags
        if decoder.status is None:
            return False, "no heartbeat"
        if not decoder.ekf_healthy(required):
            flags = decoder.ekf_flags
            return False, f"EKF flags {flags if flags is not None else 'not received'} (need {required})"
        if not sup.link_guard.latency_measured:
            return False, "measuring the link latency (TIMESYNC)"
        if sup.link_guard.latency_too_high(decoder.time_boot_s):
            return False, (
                f"link latency {decoder.latency.median_s * 1000:.0f} ms above link.latency_max_s "
                f"{sup.link_cfg.latency_max_s * 1000:.0f} ms: not engaging"
            )
        return True, "healthy"

    def on_sample(self, sample, force_n):
        sup = self.sup
        healthy, why = self.healthy()
        status = sup.decoder.status
        if healthy and not self.watchdog_asked and sup.watchdog_mode is None:
            self.watchdog_asked = True
            sup.read_watchdog_mode()
        if sup.policy == "auto":
            if status is not None and status.armed:
                sup.finish(
                    False,
                    "vehicle already armed: auto engage starts from a disarmed vehicle on the ground",
                    error="already armed",
                )
            elif healthy:
                sup.transition(Engaging(sup), "vehicle healthy: GUIDED, arm, take off")
            return super().on_sample(sample, force_n)
        # on_guided: wait for the pilot to select GUIDED in the air
        airborne = sup.altitude(sample.state) > sup.sup_cfg.airborne_altitude_m
        if healthy and status.armed and status.guided and airborne:
            sup.engage(sample, sample.state.position_ned, "pilot selected GUIDED in the air")
        else:
            why = why if not healthy else "waiting for the pilot to select GUIDED in the air"
            if why != self.wait_reason:
                self.wait_reason = why
                log.info("waiting: %s", why)
        return super().on_sample(sample, force_n)

    def on_tick(self, now_s):
        timeout_s = self.sup.sup_cfg.healthy_timeout_s
        if self.sup.policy == "auto" and now_s - self.since_s > timeout_s:
            self.sup.finish(
                False, f"vehicle not healthy after {timeout_s:g} s: {self.healthy()[1]}", error="not healthy"
            )


class Engaging(SupervisorState):
    """GUIDED, arm, take-off: one confirmed transaction after the other."""

    name = FlightState.ENGAGING

    def __init__(self, sup):
        super().__init__(sup)
        self.started_s = sup.vehicle.now()
        self.step: str | None = None  # "mode", "arm", "takeoff": the transaction in flight
        self.tx = None
        self.retry_at_s: float | None = None

    def enter(self):
        self.step = "mode"
        self.tx = self.sup.vehicle.set_mode(MODE_GUIDED)

    def on_heartbeat(self, status):
        if self.step in ("arm", "takeoff") and not status.guided:
            self.sup.yield_to_pilot(status)

    def cancel_requests(self, reason):
        if self.tx is not None:
            self.tx.cancel(reason)
        self.tx = self.retry_at_s = None

    def on_tick(self, now_s):
        sup, tx = self.sup, self.tx
        if self.retry_at_s is not None:
            if now_s >= self.retry_at_s:
                self.retry_at_s = None
                self.tx = sup.vehicle.arm()
            return
        if tx is None or tx.pending:
            return
        cfg = sup.sup_cfg
        if tx.status is TxStatus.FAILED:
            if self.step == "arm" and now_s - self.started_s < cfg.healthy_timeout_s:
                log.info("arming refused (%s); re-trying in %g s", tx.error, cfg.arm_retry_s)
                self.retry_at_s = now_s + cfg.arm_retry_s
                return
            sup.finish(False, f"engage failed: {tx.error}", error=tx.error)
            return
        altitude_m = sup.mission.altitude_m
        if self.step == "mode":
            self.step, self.tx = "arm", sup.vehicle.arm()
        elif self.step == "arm":
            self.step, self.tx = "takeoff", sup.vehicle.takeoff(altitude_m)
        elif self.step == "takeoff":
            self.step, self.tx = None, None
            sup.transition(Takeoff(sup, sup.vehicle_time_s), f"climbing to {altitude_m:g} m")
