"""What the supervisor records of a flight: events, cycles.csv rows, the TRACKING record,
the NAMED_VALUE_FLOAT it publishes and the status line (docs/architecture.md#the-apps-flight-states).

:class:`Recorder` reads the shared pieces (decoder, controller, alarm, thrust scale, wind
monitor) and writes to the :class:`~stwind_companion.app.flightlog.FlightLog` (none in unit
tests) and the vehicle link; it decides nothing about the flight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

TRUE_WIND_NAMES = ("SIM_WF_N", "SIM_WF_E")
"""NAMED_VALUE_FLOAT names of the fake autopilot's TRUE wind force (N, NED): simulator
truth, logged for scoring only (a real vehicle sends no such thing)."""


@dataclass
class TrackingRecord:
    """Per-cycle numbers kept in memory for the summary (also in cycles.csv)."""

    time_s: list[float] = field(default_factory=list)
    mission_time_s: list[float] = field(default_factory=list)
    error_xy_m: list[tuple[float, float]] = field(default_factory=list)
    wind_n: list[tuple[float, float]] = field(default_factory=list)
    true_wind_n: list[tuple[float, float] | None] = field(default_factory=list)


class Recorder:
    """The flight's logs and published values; one per :class:`~stwind_companion.app.supervisor.Supervisor`."""

    def __init__(self, config, vehicle, controller, alarm, thrust, monitor, flight_log=None):
        self.vehicle = vehicle
        self.decoder = vehicle.decoder
        self.ctl = controller
        self.alarm = alarm
        self.thrust = thrust
        self.monitor = monitor
        self.log = flight_log
        self.record = TrackingRecord()
        self.publish_period_s = 1.0 / config.mavlink.publish_rate_hz
        self._next_publish_t = -math.inf

    def event(self, time_s: float | None, kind: str, text: str) -> None:
        """One line of events.csv at vehicle time ``time_s``."""
        if self.log:
            self.log.event(time_s, kind, text)

    def true_wind(self) -> tuple[float, float] | None:
        """The simulator's true wind force (N, NED), when the autopilot sends it."""
        nv = self.decoder.named_values
        if TRUE_WIND_NAMES[0] in nv and TRUE_WIND_NAMES[1] in nv:
            return (nv[TRUE_WIND_NAMES[0]][1], nv[TRUE_WIND_NAMES[1]][1])
        return None

    def track(self, state, t_mission_s: float, ref, force) -> None:
        """One TRACKING cycle into the in-memory record (the summary's metrics)."""
        r = self.record
        r.time_s.append(state.time_s)
        r.mission_time_s.append(t_mission_s)
        r.error_xy_m.append((state.position_ned[0] - ref.position_ned[0], state.position_ned[1] - ref.position_ned[1]))
        r.wind_n.append(force)
        r.true_wind_n.append(self.true_wind())

    def publish(self, state, force) -> None:
        """WIND_FX / WIND_FY (N) and WIND_ALRM (level) at mavlink.publish_rate_hz of vehicle time."""
        if state.time_s < self._next_publish_t:
            return
        self._next_publish_t = state.time_s + self.publish_period_s
        ms = int(round(state.time_s * 1000.0))
        self.vehicle.send_named_float(ms, "WIND_FX", force[0])
        self.vehicle.send_named_float(ms, "WIND_FY", force[1])
        self.vehicle.send_named_float(ms, "WIND_ALRM", float(int(self.alarm.level)))

    def row(self, flight_state, sample, ref, setpoint, force) -> None:
        """One cycles.csv row (the columns of :data:`~stwind_companion.app.flightlog.COLUMNS`)."""
        if self.log is None:
            return
        st = sample.state
        status = self.decoder.status
        truth = self.true_wind()
        cfx, cfy = self.ctl.wind_force_estimate_n
        row = {
            "time_s": st.time_s,
            "state": flight_state.value,
            "mode": status.mode if status else "",
            "armed": int(bool(status and status.armed)),
            "commanding": int(setpoint is not None),
            "x_m": st.position_ned[0],
            "y_m": st.position_ned[1],
            "z_m": st.position_ned[2],
            "vx_m_s": st.velocity_ned[0],
            "vy_m_s": st.velocity_ned[1],
            "vz_m_s": st.velocity_ned[2],
            "roll_rad": st.roll,
            "pitch_rad": st.pitch,
            "yaw_rad": st.yaw,
            "wind_fx_n": force[0],
            "wind_fy_n": force[1],
            "wind_n": math.hypot(*force),
            "ctl_wind_fx_n": cfx,
            "ctl_wind_fy_n": cfy,
            "alarm_level": int(self.alarm.level),
            "thrust_scale": self.thrust.scale,
        }
        if ref is not None:
            row.update(zip(("ref_x_m", "ref_y_m", "ref_z_m"), ref.position_ned))
            row.update(zip(("ref_vx_m_s", "ref_vy_m_s", "ref_vz_m_s"), ref.velocity_ned))
        if setpoint is not None:
            row.update(
                cmd_roll_rad=setpoint.roll,
                cmd_pitch_rad=setpoint.pitch,
                cmd_yaw_rad=setpoint.yaw,
                cmd_thrust_n=setpoint.thrust_n,
                cmd_thrust_normalized=setpoint.thrust_normalized,
            )
        if truth is not None:
            row.update(true_wind_fx_n=truth[0], true_wind_fy_n=truth[1])
        self.log.row(row)

    def status_line(self, flight_state, sample, tracked_ref) -> str:
        """One line for the console: vehicle time, state, mode, the error (cm) to ``tracked_ref``
        (the reference of the last TRACKING cycle, None outside TRACKING), wind (N), alarm level."""
        t = f"t={sample.state.time_s:6.1f}s" if sample else "t=   -  "
        mode = self.decoder.status.mode if self.decoder.status else "-"
        err = ""
        if sample is not None and tracked_ref is not None:
            ex = sample.state.position_ned[0] - tracked_ref.position_ned[0]
            ey = sample.state.position_ned[1] - tracked_ref.position_ned[1]
            err = f" err {math.hypot(ex, ey) * 100:5.1f} cm"
        fx, fy = self.monitor.force_n
        return f"{t} {flight_state.value:<15} {mode:<9}{err} wind {math.hypot(fx, fy):4.2f} N [{self.alarm.level.name}]"
