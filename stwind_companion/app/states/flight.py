"""The companion flies: TAKEOFF (auto engage only) and TRACKING (docs/method.md#engagement).

Both hold the vehicle in GUIDED: a HEARTBEAT in another mode is the pilot's, and the
companion yields before the next sample is flown and never changes the mode back, unless
the mode is the autopilot's companion watchdog's braking during a link loss (then it
lands, docs/arducopter.md#companion-watchdog); no accepted sample for ``link.timeout_s``
is LINK_LOST; the wind alarm lands.

TRACKING: one control cycle per accepted LOCAL_POSITION_NED (with the newest ATTITUDE,
docs/method.md#latency), dt from time_boot_ms, on the mission as flown
(:class:`~stwind_companion.app.reference.FlownMission`); the setpoint is limited and encoded
by :class:`~stwind_companion.mavlink.setpoint.SetpointEncoder` with the learned thrust
scale. Yaw is held at its engage value. A link latency above ``link.latency_max_s`` lands.
"""

from __future__ import annotations

from stwind_companion.app.states.base import NO_CYCLE, FlightState, SupervisorState


class Commanding(SupervisorState):
    """What TAKEOFF and TRACKING share: the companion is responsible for the vehicle."""

    def on_heartbeat(self, status):
        if status.guided:
            return
        if self.sup.watchdog_braked(status):
            self.sup.begin_landing(f"the autopilot's watchdog switched to {status.mode} during the link loss")
        else:
            self.sup.yield_to_pilot(status)

    def on_tick(self, now_s):
        self.sup.watch_link(now_s)

    def on_wind_alarm(self, force_n):
        self.sup.begin_landing(f"wind alarm at {force_n:.1f} N")


class Takeoff(Commanding):
    """The autopilot climbs (NAV_TAKEOFF); the mission starts where the climb ends."""

    name = FlightState.TAKEOFF

    def __init__(self, sup, started_s: float | None):
        super().__init__(sup)
        self.started_s = started_s
        """Vehicle time (s since boot) the take-off was accepted."""

    def on_sample(self, sample, force_n):
        sup, state = self.sup, sample.state
        cfg = sup.sup_cfg
        target = sup.mission.altitude_m
        h = sup.altitude(state)
        if h >= cfg.takeoff_reached_fraction * target:
            # From where the take-off ended (it drifts in wind), at the mission altitude.
            x, y, _ = state.position_ned
            sup.engage(sample, (x, y, sup.ground_z_m - target), f"take-off reached {h:.2f} m")
        elif state.time_s - (self.started_s or state.time_s) > cfg.takeoff_timeout_s:
            sup.begin_landing(f"take-off reached only {h:.2f} m of {target:g} m in {cfg.takeoff_timeout_s:g} s")
        return NO_CYCLE


class Tracking(Commanding):
    """The outer loop flies the mission; at its end, LAND."""

    name = FlightState.TRACKING

    def check_gap(self, gap_s):
        if gap_s is not None and gap_s > self.sup.link_cfg.timeout_s:
            self.sup.telemetry_back(self, gap_s)

    def check_latency(self, time_s):
        sup = self.sup
        if sup.link_guard.latency_too_high(time_s):
            sup.begin_landing(
                f"link latency {sup.decoder.latency.estimate_s(time_s) * 1000:.0f} ms above "
                f"link.latency_max_s {sup.link_cfg.latency_max_s * 1000:.0f} ms"
            )

    def on_sample(self, sample, force_n):
        sup, state = self.sup, sample.state
        flown = sup.flown
        t_m = state.time_s - flown.t0_s
        if t_m >= flown.duration_s:
            sup.begin_landing("mission complete")
            return NO_CYCLE
        ref = flown.reference(t_m)
        # the laws act on the state predicted latency_s ahead, so on the reference there
        # too (docs/method.md#latency); the log keeps ref at t
        lead = sup.ctl.latency_s
        setpoint = sup.command(sample, ref if lead <= 0.0 else flown.reference(t_m + lead))
        sup.recorder.track(state, t_m, ref, force_n)
        return ref, setpoint
