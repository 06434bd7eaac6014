"""YIELDED: the pilot (or the autopilot) flies, the companion sends nothing.

Entered when a HEARTBEAT shows a mode other than GUIDED/GUIDED_NOGPS; the companion never
changes the mode back. ``on_guided`` re-engages when the pilot selects GUIDED again in the
air (never after a wind alarm); ``auto`` does not. The estimates, the alarm and the
touchdown detector go on.
"""

from __future__ import annotations

import logging

from stwind_companion.app.states.base import NO_CYCLE, FlightState, SupervisorState


class Yielded(SupervisorState):
    name = FlightState.YIELDED

    def on_sample(self, sample, force_n):
        self._reengage(sample)
        if self.sup.current is self:
            self.sup.touchdown.update(sample)
        return NO_CYCLE

    def on_wind_alarm(self, force_n):
        self.sup.event("wind", "pilot in control: land now", "CRITICAL", logging.CRITICAL)

    def _reengage(self, sample) -> None:
        sup = self.sup
        status = sup.decoder.status
        if sup.policy != "on_guided" or status is None or not (status.armed and status.guided):
            return
        if sup.alarm.alarmed:
            if not sup.reengage_refused:
                sup.reengage_refused = True
                sup.event(
                    "engage",
                    "GUIDED selected after a wind alarm: companion does not re-engage; land manually",
                    "CRITICAL",
                    logging.ERROR,
                )
            return
        if sup.altitude(sample.state) > sup.sup_cfg.airborne_altitude_m:
            sup.engage(sample, sample.state.position_ned, "pilot selected GUIDED again")
