"""The autopilot comparison's figures from one flight log (``cycles.csv``, ``events.csv``:
vehicle time, never the wall clock): tracking, the wind estimate, take-off and landing,
and the wind-ramp run's alarm (what each figure is: :mod:`stwind_companion.compare`).
The real-firmware tests compute theirs with the same code."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stwind_companion import frames
from stwind_companion.compare_flights import RAMP_LAYERS, WindRamp

CIRCLE_PERIOD_S = 20.0
STEADY_AFTER_S = 15.0
"""Tracking rows from this long after the start of the circle make the steady window."""
FORCE_FLOOR_N = 1.0
"""Below this tilt-balance force the force-estimate ratio is noise over noise (calm air):
it is not reported; the mean estimate itself is compared instead."""


@dataclass
class TrackingFigures:
    mse_x_m2: float
    mse_y_m2: float
    rmse_steady_m: float
    max_error_m: float
    mean_wind_estimate_n: float
    tilt_balance_force_n: float
    mean_tilt_deg: float

    @property
    def force_ratio(self) -> float:
        """Mean force estimate / the force the mean tilt balances."""
        return self.mean_wind_estimate_n / self.tilt_balance_force_n if self.tilt_balance_force_n > 0 else math.nan


def tracking_figures(c: dict[str, np.ndarray], mass_kg: float) -> TrackingFigures:
    """The paper-circle figures over the TRACKING rows of a flight log.

    The steady window is from ``STEADY_AFTER_S`` to the end; the wind comparison averages
    over whole circle periods inside it (the tilt the circle itself needs averages out):
    mean of the estimate's vector vs m g tan(tilt) of the mean tilt vector.
    """
    tracking = c["state"] == "TRACKING"
    t = c["time_s"][tracking]
    t = t - t[0]
    ex = (c["x_m"] - c["ref_x_m"])[tracking]
    ey = (c["y_m"] - c["ref_y_m"])[tracking]
    err = np.hypot(ex, ey)
    steady = t >= STEADY_AFTER_S
    periods = math.floor((t[-1] - STEADY_AFTER_S) / CIRCLE_PERIOD_S)
    if periods < 1:
        raise ValueError(f"only {t[-1]:.1f} s of tracking: no whole circle period after {STEADY_AFTER_S:g} s")
    whole = steady & (t < STEADY_AFTER_S + periods * CIRCLE_PERIOD_S)
    fx = np.mean(c["wind_fx_n"][tracking][whole])
    fy = np.mean(c["wind_fy_n"][tracking][whole])
    # tilt of the thrust vector from the measured attitude (NED, R e3)
    roll, pitch, yaw = (c[k][tracking][whole] for k in ("roll_rad", "pitch_rad", "yaw_rad"))
    zx = np.cos(roll) * np.sin(pitch) * np.cos(yaw) + np.sin(roll) * np.sin(yaw)
    zy = np.cos(roll) * np.sin(pitch) * np.sin(yaw) - np.sin(roll) * np.cos(yaw)
    zz = np.cos(roll) * np.cos(pitch)
    mean_tilt = math.atan2(math.hypot(np.mean(zx), np.mean(zy)), np.mean(zz))
    return TrackingFigures(
        mse_x_m2=float(np.mean(ex**2)),
        mse_y_m2=float(np.mean(ey**2)),
        rmse_steady_m=float(np.sqrt(np.mean(err[steady] ** 2))),
        max_error_m=float(err.max()),
        mean_wind_estimate_n=math.hypot(fx, fy),
        tilt_balance_force_n=mass_kg * frames.GRAVITY_M_S2 * math.tan(mean_tilt),
        mean_tilt_deg=math.degrees(mean_tilt),
    )


@dataclass
class FlightFigures:
    """What the comparison reports for one flight (None: the flight never got there)."""

    rmse_steady_m: float
    mse_x_m2: float
    mse_y_m2: float
    force_ratio: float | None
    wind_estimate_n: float
    mean_tilt_deg: float
    takeoff_s: float | None
    land_s: float | None
    land_drift_m: float | None
    touchdown_to_disarm_s: float | None


def _transition_time(events: list[dict], prefix: str) -> float | None:
    for e in events:
        if e["kind"] == "state" and e["text"].startswith(prefix) and e["time_s"]:
            return float(e["time_s"])
    return None


TOUCHDOWN_M = 0.05
"""The vehicle is down at the first sample within this height of its take-off ground."""


def _touchdown_time(c: dict[str, np.ndarray], after_s: float | None) -> float | None:
    """The first sample after ``after_s`` within ``TOUCHDOWN_M`` of the take-off ground
    (the height of the first armed sample). Not the companion's own touchdown event: that
    also waits for the vertical speed to settle, which takes longer on the real SITL's
    estimate (0.3-0.8 s) than on the fake's and would blur the touchdown -> disarm time."""
    if after_s is None:
        return None
    armed = np.flatnonzero(c["armed"] > 0.5)
    if not armed.size:
        return None
    ground_z = c["z_m"][armed[0]]
    down = np.flatnonzero((c["time_s"] >= after_s) & (c["z_m"] >= ground_z - TOUCHDOWN_M))
    return float(c["time_s"][down[0]]) if down.size else None


def flight_figures(flight_dir: Path, mass_kg: float) -> FlightFigures:
    """The comparison's figures from one flight folder (``cycles.csv``, ``events.csv``)."""
    from stwind_companion.app.flightlog import read_cycles

    c = {k: np.asarray(v) for k, v in read_cycles(flight_dir).items()}
    with open(flight_dir / "events.csv", newline="") as f:
        events = list(csv.DictReader(f))
    tr = tracking_figures(c, mass_kg)
    t_takeoff = _transition_time(events, "ENGAGING -> TAKEOFF")
    t_tracking = _transition_time(events, "TAKEOFF -> TRACKING")
    t_landing = _transition_time(events, "TRACKING -> LANDING")
    touchdown = _touchdown_time(c, t_landing)
    done = _transition_time(events, "LANDING -> DONE: landed and disarmed")
    drift = None
    if t_landing is not None and touchdown is not None:
        t = c["time_s"]
        i0, i1 = int(np.searchsorted(t, t_landing)), int(np.searchsorted(t, touchdown))
        i1 = min(i1, len(t) - 1)
        drift = float(math.hypot(c["x_m"][i1] - c["x_m"][i0], c["y_m"][i1] - c["y_m"][i0]))
    return FlightFigures(
        rmse_steady_m=tr.rmse_steady_m,
        mse_x_m2=tr.mse_x_m2,
        mse_y_m2=tr.mse_y_m2,
        force_ratio=tr.force_ratio if tr.tilt_balance_force_n >= FORCE_FLOOR_N else None,
        wind_estimate_n=tr.mean_wind_estimate_n,
        mean_tilt_deg=tr.mean_tilt_deg,
        takeoff_s=None if t_takeoff is None or t_tracking is None else t_tracking - t_takeoff,
        land_s=None if t_landing is None or touchdown is None else touchdown - t_landing,
        land_drift_m=drift,
        touchdown_to_disarm_s=None if touchdown is None or done is None else done - touchdown,
    )


@dataclass
class RampFigures:
    """The wind-ramp run: the alarm's delay after the estimate crosses the alarm level
    (the start of the last uninterrupted run above it), the SIM_WIND_SPD set at the
    alarm and the estimate then, the horizontal drift from the alarm to touchdown."""

    alarm_delay_s: float | None
    alarm_wind_m_s: float | None
    alarm_estimate_n: float | None
    alarm_land_drift_m: float | None


def ramp_figures(flight_dir: Path, ramp: WindRamp) -> RampFigures:
    from stwind_companion.app.flightlog import read_cycles

    c = {k: np.asarray(v) for k, v in read_cycles(flight_dir).items()}
    with open(flight_dir / "events.csv", newline="") as f:
        texts = [(float(e["time_s"]), e["text"]) for e in csv.DictReader(f) if e["time_s"]]
    alarm_t = next((t for t, x in texts if x.startswith("WIND ALARM")), None)
    if alarm_t is None:
        return RampFigures(None, None, None, None)
    level = RAMP_LAYERS[0]["alarm"]["alarm_force_n"]
    t = c["time_s"]
    below = np.flatnonzero((c["wind_n"] <= level) & (t < alarm_t))
    crossing_t = float(t[below[-1] + 1]) if below.size else math.nan
    at_alarm = int(np.searchsorted(t, alarm_t))
    touchdown = _touchdown_time(c, alarm_t)
    drift = None
    if touchdown is not None:
        i1 = min(int(np.searchsorted(t, touchdown)), len(t) - 1)
        drift = float(math.hypot(c["x_m"][i1] - c["x_m"][at_alarm], c["y_m"][i1] - c["y_m"][at_alarm]))
    return RampFigures(alarm_t - crossing_t, ramp.speed_at(alarm_t), float(c["wind_n"][at_alarm]), drift)
