"""Summary of a replay: force per flight phase, and what the alarm would have done.

A phase is a stretch of constant (flight mode, flying): e.g. "GUIDED on the ground",
"GUIDED flying", "LAND flying". Per phase: peak and mean |F_hat| (N and m/s^2), the
mean force vector and where it points, and the time spent above the warning and alarm
levels. Overall: when the warning and the alarm would have fired (the shared
:class:`~stwind_companion.alarm.WindAlarm`, with its hold times) and how long the
vehicle flew above each level (no hold time: every sample above counts). Where the log
carries the true force, the estimate's error against it in flight, ``replay.settle_s``
after each take-off or observer restart.
"""

from __future__ import annotations

import math

import numpy as np

from stwind_companion.alarm import AlarmLevel
from stwind_companion.frames import bearing_deg
from stwind_companion.replay.engine import ReplayResult


def _segments(keys: list) -> list[tuple[int, int]]:
    """[start, end) index ranges of runs of equal keys."""
    out, start = [], 0
    for i in range(1, len(keys) + 1):
        if i == len(keys) or keys[i] != keys[start]:
            out.append((start, i))
            start = i
    return out


def _round(x: float, nd: int = 4) -> float | None:
    return None if x is None or not math.isfinite(x) else round(float(x), nd)


def _truth_error(r: ReplayResult, sel: np.ndarray) -> dict:
    """|F_hat - F_true| over the selected samples that have a logged truth ({} if none)."""
    scored = sel & r.valid & np.all(np.isfinite(r.true_force_n), axis=1)
    if not scored.any():
        return {}
    err = np.hypot(*(r.force_n[scored] - r.true_force_n[scored]).T)
    true_mag = np.hypot(*r.true_force_n[scored].T)
    rms = float(np.sqrt(np.mean(err**2)))
    return {
        "first_scored_s": _round(r.time_s[scored][0], 2),
        "scored_s": _round(np.count_nonzero(scored) / r.rate_hz, 2),
        "mean_true_force_n": _round(true_mag.mean()),
        "rms_error_n": _round(rms),
        "max_error_n": _round(err.max()),
        "rms_error_fraction": _round(rms / true_mag.mean()) if true_mag.mean() > 0 else None,
    }


def summarize(result: ReplayResult) -> dict:
    r, th = result, result.thresholds
    dt = 1.0 / r.rate_hz
    mag = r.force_magnitude_n
    good = r.valid & np.isfinite(mag)
    flying = good & r.flying
    phases = []
    for a, b in _segments(list(zip(r.mode, r.flying.tolist()))):
        sel = np.zeros(r.time_s.size, dtype=bool)
        sel[a:b] = True
        sel &= good
        entry = {
            "mode": r.mode[a],
            "flying": bool(r.flying[a]),
            "start_s": _round(r.time_s[a], 2),
            "end_s": _round(r.time_s[b - 1] + dt, 2),
            "duration_s": _round((b - a) * dt, 2),
        }
        if sel.any():
            i_peak = int(np.nanargmax(np.where(sel, mag, -np.inf)))
            mean_vec = r.force_n[sel].mean(axis=0)
            entry.update(
                {
                    "peak_force_n": _round(mag[i_peak]),
                    "peak_accel_m_s2": _round(mag[i_peak] / r.mass_kg),
                    "peak_time_s": _round(r.time_s[i_peak], 2),
                    "mean_force_n": _round(mag[sel].mean()),
                    "mean_accel_m_s2": _round(mag[sel].mean() / r.mass_kg),
                    "mean_force_ned_n": [_round(mean_vec[0]), _round(mean_vec[1])],
                    "mean_force_points_to_deg": _round(bearing_deg(*mean_vec), 1),
                    "time_above_warn_s": _round(np.count_nonzero(sel & (mag > th.warn_force_n)) * dt, 2),
                    "time_above_alarm_s": _round(np.count_nonzero(sel & (mag > th.alarm_force_n)) * dt, 2),
                }
            )
            if r.true_force_n is not None:
                entry.update(_truth_error(r, sel & r.flying & r.settled))
        phases.append(entry)

    def level_report(level: AlarmLevel, force_n: float, hold_s: float) -> dict:
        fired = [e for e in r.events if e.level is level]
        return {
            "force_n": _round(force_n),
            "accel_m_s2": _round(force_n / r.mass_kg),
            "hold_s": hold_s,
            "fired_at_s": [_round(e.time_s, 2) for e in fired],
            "flight_time_above_s": _round(np.count_nonzero(flying & (mag > force_n)) * dt, 2),
        }

    truth = None
    if r.true_force_n is not None:
        report = _truth_error(r, flying & r.settled)
        if report:
            truth = {"source": r.flight.true_force.source, **report}
    # the learned thrust scale in flight (at touchdown, before the land detector fires,
    # the ground carries part of the weight and biases it)
    k_flying = float(np.median(r.thrust_scale[flying])) if flying.any() else 1.0
    peak = int(np.nanargmax(np.where(flying, mag, -np.inf))) if flying.any() else None
    return {
        "log": str(r.flight.path),
        "format": r.flight.format,
        "sources": r.flight.sources,
        "mass_kg": r.mass_kg,
        "mass_source": r.mass_source,
        "rate_hz": r.rate_hz,
        "span_s": [_round(r.time_s[0], 2), _round(r.time_s[-1], 2)],
        "samples": int(r.time_s.size),
        "valid_fraction": _round(np.count_nonzero(r.valid) / r.time_s.size),
        "flight_time_s": _round(np.count_nonzero(flying) * dt, 2),
        "hover_throttle_logged": _round(r.flight.hover_throttle),
        "thrust_scale_median_flying": _round(k_flying),
        "hover_throttle_effective": _round(r.flight.hover_throttle / k_flying),
        "peak_flying": None
        if peak is None
        else {
            "force_n": _round(mag[peak]),
            "accel_m_s2": _round(mag[peak] / r.mass_kg),
            "time_s": _round(r.time_s[peak], 2),
            "points_to_deg": _round(bearing_deg(*r.force_n[peak]), 1),
        },
        "thresholds": {
            "scaling": th.scaling,
            "factor": _round(th.factor),
            "angle_max_deg": _round(th.angle_max_deg, 2),
            "capacity_n": _round(th.capacity_n),
        },
        "truth": truth,
        "warning": level_report(AlarmLevel.WARNING, th.warn_force_n, th.warn_hold_s),
        "alarm": level_report(AlarmLevel.ALARM, th.alarm_force_n, th.alarm_hold_s),
        "mode_changes": [{"time_s": _round(t, 3), "mode": m} for t, m in r.flight.mode.changes()],
        "phases": phases,
        "log_warnings": list(r.warnings),
    }
