"""One flight of the companion app: connect, check, supervise, log.

:class:`Flight` is what ``stwind-companion run`` and ``demo`` use (and what the service
wrapper does): :meth:`Flight.connect` is the CONNECTING phase (heartbeat,
streams, GUID_OPTIONS, ANGLE_MAX, MOT_THST_HOVER), :meth:`Flight.run` the loop, one
``pump`` + ``step`` per message, until the supervisor is DONE, and :meth:`Flight.close`
writes ``summary.json`` and closes the logs.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from stwind_companion.app.flightlog import FlightLog, new_flight_dir
from stwind_companion.app.mission import load_mission
from stwind_companion.app.supervisor import FlightOutcome, FlightState, Supervisor
from stwind_companion.control import make_controller
from stwind_companion.mavlink import EngageRefused, VehicleClock, VehicleLink
from stwind_companion.mavlink.vehicle import land_capacity_n

log = logging.getLogger(__name__)

HEARTBEAT_WAIT_S = 30.0
"""Vehicle seconds to wait for the autopilot's first heartbeat (a booting flight controller)."""

DEFAULT_HOVER_THROTTLE = 0.35
"""ArduCopter's MOT_THST_HOVER default, used if the parameter cannot be read (the online
thrust-scale estimate corrects it in flight)."""

STEADY_AFTER_S = 15.0
"""Mission time after which the error is "steady" (docs/method.md#scenarios-and-metrics)."""

POLL_S = 0.05
"""Longest wait for one message; ticks (timeouts, retries) run at least this often."""


@dataclass
class ConnectInfo:
    guid_options: int
    angle_max_rad: float | None
    hover_throttle: float
    hover_throttle_reported: bool
    streams: dict
    watchdog_mode: int | None = None
    """STW_WD_MODE of the autopilot's companion watchdog script; None when not installed."""


def flight_metrics(record, alarm_force_n: float) -> dict:
    """The metrics of docs/method.md#scenarios-and-metrics over the TRACKING cycles, with the
    force error where truth is known."""
    out: dict = {"cycles": len(record.time_s)}
    if not record.time_s:
        return out
    t_m = np.asarray(record.mission_time_s)
    err = np.asarray(record.error_xy_m)
    e_h = np.hypot(err[:, 0], err[:, 1])
    steady = t_m > STEADY_AFTER_S
    est = np.asarray(record.wind_n)
    out.update(
        mse_x_m2=float(np.mean(err[:, 0] ** 2)),
        mse_y_m2=float(np.mean(err[:, 1] ** 2)),
        rmse_m=float(np.sqrt(np.mean(e_h**2))),
        max_error_m=float(e_h.max()),
        rmse_steady_m=float(np.sqrt(np.mean(e_h[steady] ** 2))) if steady.any() else None,
        peak_wind_estimate_n=float(np.hypot(est[:, 0], est[:, 1]).max()),
    )
    truth = [(i, tw) for i, tw in enumerate(record.true_wind_n) if tw is not None]
    if truth:
        idx = np.array([i for i, _ in truth])
        tw = np.array([tw for _, tw in truth])
        win = steady[idx]
        if win.any():
            d = est[idx][win] - tw[win]
            mag = float(np.mean(np.hypot(tw[win, 0], tw[win, 1])))
            rms = float(np.sqrt(np.mean(d[:, 0] ** 2 + d[:, 1] ** 2)))
            out.update(
                force_rms_error_n=rms, force_relative_error=rms / mag if mag > 0.05 else None, true_wind_mean_n=mag
            )
    return out


class Flight:
    """Connect to an autopilot and fly one mission with the supervisor."""

    def __init__(
        self,
        config,
        *,
        url: str | None = None,
        mission: str | None = None,
        controller: str | None = None,
        log_dir: str | Path | None = None,
        time_scale: float = 1.0,
    ):
        self.config = config
        self.url = url or config.mavlink.connect
        self.mission = load_mission(config, mission)
        self.controller_name = controller or config.controller.name
        self.controller = make_controller(self.controller_name, config)
        self.clock = VehicleClock(time_scale)
        self.folder = new_flight_dir(log_dir or config.logging.log_dir)
        self.flight_log = FlightLog(self.folder, csv_enabled=config.logging.csv)
        self.vehicle: VehicleLink | None = None
        self.supervisor: Supervisor | None = None
        self.info: ConnectInfo | None = None
        self.wall_start = time.monotonic()
        self._closed = False

    # --- CONNECTING ------------------------------------------------------------------

    def connect(self) -> ConnectInfo:
        """Open the link and run the connect-time checks; EngageRefused says how to fix."""
        cfg = self.config
        tlog = self.flight_log.tlog_path if cfg.logging.tlog else None
        self.flight_log.event(None, "state", f"CONNECTING to {self.url}")
        log.info(
            "CONNECTING to %s (mission %s, controller %s, logs in %s)",
            self.url,
            self.mission.name,
            self.controller_name,
            self.folder,
        )
        self.vehicle = vehicle = VehicleLink.open(cfg, self.url, tlog_path=tlog, clock=self.clock)
        vehicle.wait_heartbeat(HEARTBEAT_WAIT_S)
        report = vehicle.setup_streams(cfg.mavlink.streams)
        try:
            guid = vehicle.check_guid_options(cfg.mavlink.set_guid_options)
        except EngageRefused as exc:
            vehicle.send_statustext("CRITICAL", "STW: GUID_OPTIONS lacks bit 3 (8): companion refuses to fly")
            self.flight_log.event(None, "refused", str(exc))
            raise
        angle_max = vehicle.read_angle_max_rad()
        hover = vehicle.read_hover_throttle()
        if hover is None:
            log.warning(
                "MOT_THST_HOVER unreadable: assuming %.2f, the online thrust scale will correct it",
                DEFAULT_HOVER_THROTTLE,
            )
        watchdog = vehicle.probe_param("STW_WD_MODE")
        self.info = ConnectInfo(
            guid,
            angle_max,
            hover or DEFAULT_HOVER_THROTTLE,
            hover is not None,
            dict(report.interval_result),
            None if watchdog is None else int(watchdog),
        )
        if watchdog is None:
            log.info(
                "no companion watchdog on the autopilot (STW_WD_MODE): a link loss levels the vehicle "
                "after GUID_TIMEOUT and it drifts (docs/arducopter.md#companion-watchdog)"
            )
        if angle_max is not None:
            log.info(
                "autopilot ANGLE_MAX %.0f deg: LAND holds up to %.1f N",
                math.degrees(angle_max),
                land_capacity_n(cfg.vehicle.mass_kg, angle_max),
            )
        self.supervisor = Supervisor(
            cfg,
            vehicle,
            self.controller,
            self.mission,
            hover_throttle=self.info.hover_throttle,
            autopilot_angle_max_rad=angle_max,
            flight_log=self.flight_log,
            watchdog_mode=self.info.watchdog_mode,
        )
        return self.info

    # --- the loop --------------------------------------------------------------------

    def run(self, on_status=None, status_period_s: float | None = None, should_stop=None) -> FlightOutcome:
        """Supervise until DONE; ``on_status(line)`` every ``status_period_s`` wall seconds."""
        if self.supervisor is None:
            self.connect()
        sup, vehicle = self.supervisor, self.vehicle
        sup.start()
        period = status_period_s if status_period_s is not None else self.config.logging.status_period_s
        next_status = time.monotonic()
        while not sup.done:
            sample = vehicle.pump(POLL_S)
            sup.step(sample)
            if on_status is not None and time.monotonic() >= next_status:
                next_status = time.monotonic() + period
                on_status(sup.status_line())
            if should_stop is not None and should_stop():
                sup.abort("stopped by the caller")
        if on_status is not None:
            on_status(sup.status_line())
        return sup.outcome

    def summary(self) -> dict:
        sup = self.supervisor
        out = {
            "url": self.url,
            "mission": self.mission.name,
            "controller": self.controller_name,
            "log_folder": str(self.folder),
            "wall_time_s": time.monotonic() - self.wall_start,
            "connect": asdict(self.info) if self.info else None,
        }
        if sup is not None:
            o = sup.outcome
            out["outcome"] = asdict(o)
            out["thrust_scale"] = sup.thrust.scale
            out["alarm_levels_n"] = {"warn": sup.alarm.warn_force_n, "alarm": sup.alarm.alarm_force_n}
            out["metrics"] = flight_metrics(sup.record, sup.alarm.alarm_force_n)
            out["setpoints_sent"] = self.vehicle.setpoints_sent
            out["telemetry_rejected"] = dict(self.vehicle.decoder.rejected)
            out["link"] = dict(self.vehicle.link.counters)
            out["final_state"] = sup.state.value
        return out

    def close(self) -> dict:
        if self._closed:
            return {}
        self._closed = True
        summary = self.summary()
        self.flight_log.write_summary(summary)
        self.flight_log.close()
        if self.vehicle is not None:
            self.vehicle.close()
        return summary


__all__ = ["ConnectInfo", "Flight", "FlightState", "flight_metrics"]
