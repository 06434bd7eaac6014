"""Replay outputs: per-sample CSV, summary JSON / text, and a Fig. 6-style plot."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from stwind_companion.figures import pyplot, save, threshold_lines
from stwind_companion.frames import rad_to_deg, tilt_angle
from stwind_companion.replay.engine import LEVEL_NAMES, ReplayResult

CSV_COLUMNS = (
    "time_s",
    "fx_n",
    "fy_n",
    "fx_m_s2",
    "fy_m_s2",
    "force_n",
    "accel_m_s2",
    "alarm_state",
    "mode",
    "armed",
    "flying",
    "valid",
    "thrust_n",
    "thrust_scale",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
    "tilt_deg",
    "vn_m_s",
    "ve_m_s",
    "vd_m_s",
    "true_fx_n",
    "true_fy_n",
)


def output_stem(log_path: Path) -> str:
    """``00000001.BIN`` -> ``00000001_bin``: a .BIN and a .tlog in one folder do not collide."""
    return f"{log_path.stem}_{log_path.suffix.lstrip('.').lower() or 'log'}"


def _num(x: float, fmt: str) -> str:
    return "" if not math.isfinite(x) else format(x, fmt)


def write_csv(result: ReplayResult, path: Path) -> Path:
    r = result
    acc = r.accel_m_s2
    mag = r.force_magnitude_n
    truth = r.true_force_n if r.true_force_n is not None else np.full((r.time_s.size, 2), np.nan)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for k in range(r.time_s.size):
            roll, pitch, yaw = r.attitude_rad[k]
            w.writerow(
                (
                    f"{r.time_s[k]:.3f}",
                    _num(r.force_n[k, 0], ".4f"),
                    _num(r.force_n[k, 1], ".4f"),
                    _num(acc[k, 0], ".4f"),
                    _num(acc[k, 1], ".4f"),
                    _num(mag[k], ".4f"),
                    _num(mag[k] / r.mass_kg, ".4f"),
                    LEVEL_NAMES[r.alarm_level[k]],
                    r.mode[k],
                    int(r.armed[k]),
                    int(r.flying[k]),
                    int(r.valid[k]),
                    _num(r.thrust_n[k], ".3f"),
                    f"{r.thrust_scale[k]:.4f}",
                    f"{rad_to_deg(roll):.3f}",
                    f"{rad_to_deg(pitch):.3f}",
                    f"{rad_to_deg(yaw) % 360.0:.3f}",
                    f"{rad_to_deg(tilt_angle(roll, pitch)):.3f}",
                    f"{r.velocity_ned[k, 0]:.4f}",
                    f"{r.velocity_ned[k, 1]:.4f}",
                    f"{r.velocity_ned[k, 2]:.4f}",
                    _num(truth[k, 0], ".4f"),
                    _num(truth[k, 1], ".4f"),
                )
            )
    return path


def write_json(summary: dict, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return path


def format_text(summary: dict) -> str:
    s = summary
    lines = [
        f"{s['log']} ({s['format']}): {s['span_s'][0]:.1f}-{s['span_s'][1]:.1f} s at {s['rate_hz']:g} Hz, "
        f"flying {s['flight_time_s']:.1f} s; mass {s['mass_kg']:g} kg ({s['mass_source']})",
        "  sources: " + ", ".join(f"{k} {v}" for k, v in s["sources"].items()),
        f"  hover throttle: logged {s['hover_throttle_logged']}, effective {s['hover_throttle_effective']}"
        f" (thrust scale, median in flight, {s['thrust_scale_median_flying']})",
    ]
    for key in ("warning", "alarm"):
        lv = s[key]
        fired = ", ".join(f"{t:.2f} s" for t in lv["fired_at_s"]) or "never"
        lines.append(
            f"  {key}: > {lv['force_n']:.2f} N ({lv['accel_m_s2']:.2f} m/s^2) for {lv['hold_s']:g} s: fired {fired};"
            f" flew {lv['flight_time_above_s']:.2f} s above"
        )
    th = s["thresholds"]
    lines.append(
        f"  levels: scaling '{th['scaling']}' x{th['factor']}, tilt capacity {th['capacity_n']} N at {th['angle_max_deg']} deg"
    )
    if s["truth"]:
        tr = s["truth"]
        lines.append(
            f"  vs the logged true force ({tr['source']}, {tr['scored_s']:.1f} s scored from {tr['first_scored_s']:.1f} s):"
            f" RMS error {tr['rms_error_n']:.3f} N = {100 * tr['rms_error_fraction']:.1f} % of {tr['mean_true_force_n']:.2f} N"
        )
    if s["peak_flying"]:
        p = s["peak_flying"]
        lines.append(
            f"  peak in flight: {p['force_n']:.2f} N ({p['accel_m_s2']:.3f} m/s^2) at {p['time_s']:.2f} s, toward {p['points_to_deg']:.0f} deg"
        )
    lines.append(
        f"  {'phase':<22}{'from s':>8}{'to s':>8}{'peak N':>9}{'mean N':>9}{'toward':>8}{'>warn s':>9}{'>alarm s':>9}"
        + (f"{'err N':>9}" if s["truth"] else "")
    )
    for ph in s["phases"]:
        name = f"{ph['mode']} {'flying' if ph['flying'] else 'ground'}"
        if "peak_force_n" in ph:
            truth = f"{ph['rms_error_n']:>9.3f}" if "rms_error_n" in ph else ""
            lines.append(
                f"  {name:<22}{ph['start_s']:>8.1f}{ph['end_s']:>8.1f}{ph['peak_force_n']:>9.2f}{ph['mean_force_n']:>9.2f}"
                f"{ph['mean_force_points_to_deg']:>8.0f}{ph['time_above_warn_s']:>9.2f}{ph['time_above_alarm_s']:>9.2f}{truth}"
            )
        else:
            lines.append(f"  {name:<22}{ph['start_s']:>8.1f}{ph['end_s']:>8.1f}   (no valid samples)")
    lines += [f"  warning: {w}" for w in s["log_warnings"]]
    return "\n".join(lines)


def plot(result: ReplayResult, path: Path) -> Path:
    """Fig. 6 of the paper for a log: F_x, F_y (N, NED) with the thresholds, modes marked."""
    plt = pyplot()

    r, th = result, result.thresholds
    fig, ax = plt.subplots(figsize=(11, 4.8))
    t = r.time_s
    ax.plot(t, r.force_n[:, 0], lw=0.9, label="F_x (north)")
    ax.plot(t, r.force_n[:, 1], lw=0.9, label="F_y (east)")
    ax.plot(t, r.force_magnitude_n, "k", lw=0.6, alpha=0.6, label="|F_xy|")
    if r.true_force_n is not None:
        ax.plot(t, r.true_force_n[:, 0], "C0--", lw=0.8, label="F_x true")
        ax.plot(t, r.true_force_n[:, 1], "C1--", lw=0.8, label="F_y true")
    threshold_lines(ax, th.warn_force_n, th.alarm_force_n)
    # on the ground the estimate measures the ground's reaction: grey those stretches out
    ax.fill_between(
        t, 0, 1, where=~r.flying, color="0.85", alpha=0.5, transform=ax.get_xaxis_transform(), label="not flying"
    )
    for level, color in ((1, "orange"), (2, "red")):
        ax.fill_between(
            t, 0, 1, where=r.alarm_level == level, color=color, alpha=0.12, transform=ax.get_xaxis_transform()
        )
    changes = [(t[0], r.mode[0])] + [c for c in r.flight.mode.changes() if t[0] < c[0] <= t[-1]]
    for i, (t_change, mode) in enumerate(changes):
        ax.axvline(t_change, color="0.4", lw=0.7, ls=":")
        # alternate the label height so close mode changes stay readable
        ax.text(
            t_change,
            0.98 - 0.05 * (i % 2),
            f" {mode}",
            transform=ax.get_xaxis_transform(),
            va="top",
            fontsize=8,
            color="0.3",
        )
    ax.secondary_yaxis("right", functions=(lambda f: f / r.mass_kg, lambda a: a * r.mass_kg)).set_ylabel(
        "F / m (m/s^2)"
    )
    finite = r.force_n[np.isfinite(r.force_n)]
    span = max(th.alarm_force_n, float(np.abs(finite).max()) if finite.size else 0.0) * 1.15
    ax.set_ylim(-span, span)
    ax.set_xlabel("time since boot (s)")
    ax.set_ylabel(f"estimated wind force (N, NED; m = {r.mass_kg:g} kg)")
    ax.set_title(f"{r.flight.path.name}: estimated wind forces in the earth frame")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower left", ncol=3)
    fig.tight_layout()
    return save(fig, path)
