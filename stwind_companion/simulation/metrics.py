"""Scores of one run (docs/method.md#scenarios-and-metrics), from its logged time series."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

STEADY_AFTER_S = 15.0
"""'RMSE after t = 15 s (steady)'; the force error is scored over the same window."""


@dataclass(frozen=True)
class RunMetrics:
    mse_x: float  # m^2, the paper's mu_ex
    mse_y: float  # m^2, mu_ey
    rmse_xy: float  # m, horizontal
    max_err: float  # m, horizontal
    rmse_steady: float  # m, horizontal, t > 15 s
    force_rms_err: float | None  # N, |F_hat - F_true| RMS for t > 15 s (observer controllers)
    force_rel_err: float | None  # force_rms_err / mean |F_true| over the same window
    peak_force_estimate_n: float | None
    max_tilt_deg: float
    thrust_min_n: float
    thrust_max_n: float
    alarm_time_s: float | None  # first alarm, sim time
    detection_delay_s: float | None  # alarm time - time |F_true| crossed the alarm level
    warnings: int  # warning episodes
    alarms: int  # alarm episodes
    landed: bool | None  # for scenarios that land on alarm

    def to_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def compute_metrics(log, alarm_force_n: float, has_observer: bool) -> RunMetrics:
    """Metrics of a :class:`~stwind_companion.simulation.runner.RunLog`."""
    t = log.time_s
    track = ~log.landing  # the tracking part of the run (no landing descent)
    err = log.position_ned[:, :2] - log.reference_ned[:, :2]
    ex, ey = err[track, 0], err[track, 1]
    e_h = np.hypot(ex, ey)
    steady = t[track] > STEADY_AFTER_S
    force_err = rel = peak = None
    if has_observer:
        window = (t > STEADY_AFTER_S) & track
        diff = log.force_estimate_n[window] - log.force_true_n[window, :2]
        force_err = _rms(np.hypot(diff[:, 0], diff[:, 1]))
        true_mag = float(np.mean(np.hypot(*log.force_true_n[window, :2].T))) if window.any() else 0.0
        rel = force_err / true_mag if true_mag > 0.05 else None
        peak = float(np.max(np.hypot(*log.force_estimate_n.T)))
    delay = None
    if log.alarm_time_s is not None:
        above = np.nonzero(np.hypot(*log.force_true_n[:, :2].T) > alarm_force_n)[0]
        if above.size:
            delay = log.alarm_time_s - float(t[above[0]])
    return RunMetrics(
        mse_x=float(np.mean(ex * ex)),
        mse_y=float(np.mean(ey * ey)),
        rmse_xy=_rms(e_h),
        max_err=float(np.max(e_h)),
        rmse_steady=_rms(e_h[steady]),
        force_rms_err=force_err,
        force_rel_err=rel,
        peak_force_estimate_n=peak,
        max_tilt_deg=float(np.degrees(np.max(log.tilt_rad))),
        thrust_min_n=float(np.min(log.thrust_n)),
        thrust_max_n=float(np.max(log.thrust_n)),
        alarm_time_s=log.alarm_time_s,
        detection_delay_s=delay,
        warnings=log.warnings,
        alarms=log.alarms,
        landed=log.landed,
    )
