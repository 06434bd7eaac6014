"""``stwind-companion plot LOG_DIR``: a flight's figures from its log folder.

Three panels from ``cycles.csv`` (matplotlib, Agg backend, no display needed): the
track against the reference in map view (the paper's Fig. 3-5), the horizontal error
over time, and the wind-force estimate with the warning and alarm levels, the
simulator's true force where it was logged, and the alarm time (the paper's Fig. 6).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from stwind_companion.app.flightlog import read_cycles
from stwind_companion.figures import finish_map_axes, pyplot, save, threshold_lines


def _summary(folder: Path) -> dict:
    try:
        return json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return {}


def plot_flight(
    folder: str | Path,
    out: str | Path | None = None,
    warn_force_n: float | None = None,
    alarm_force_n: float | None = None,
) -> Path:
    """Write the flight's figure (default ``LOG_DIR/flight.png``); returns its path."""
    plt = pyplot()

    folder = Path(folder)
    cols = read_cycles(folder)
    if not cols["time_s"]:
        raise ValueError(f"{folder / 'cycles.csv'}: no telemetry rows to plot")
    summary = _summary(folder)
    levels = summary.get("alarm_levels_n", {})
    warn = warn_force_n if warn_force_n is not None else levels.get("warn")
    alarm = alarm_force_n if alarm_force_n is not None else levels.get("alarm")
    a = {k: np.asarray(v) for k, v in cols.items() if k not in ("state", "mode")}
    states = np.asarray(cols["state"])
    t = a["time_s"]
    tracking = states == "TRACKING"
    has_ref = np.isfinite(a["ref_x_m"])

    fig, (ax_xy, ax_e, ax_f) = plt.subplots(1, 3, figsize=(17, 5.5))
    ax_xy.plot(a["ref_y_m"][has_ref], a["ref_x_m"][has_ref], "k--", lw=1.2, label="reference")
    ax_xy.plot(a["y_m"], a["x_m"], color="0.7", lw=0.8, label="whole flight")
    ax_xy.plot(
        np.where(tracking, a["y_m"], np.nan),
        np.where(tracking, a["x_m"], np.nan),
        "C0",
        lw=1.2,
        label="tracking (companion in control)",
    )
    finish_map_axes(ax_xy)

    err = np.hypot(a["x_m"] - a["ref_x_m"], a["y_m"] - a["ref_y_m"])
    ax_e.plot(t, np.where(has_ref, err * 100.0, np.nan), "C0", lw=1.0, label="horizontal error")
    ax_e.plot(t, np.where(has_ref, (a["z_m"] - a["ref_z_m"]) * 100.0, np.nan), "C2", lw=0.8, label="z error")
    ax_e.set_xlabel("time since boot (s)")
    ax_e.set_ylabel("error (cm)")
    ax_e.grid(True, alpha=0.3)
    metrics = summary.get("metrics", {})
    if metrics.get("rmse_m") is not None:
        steady = metrics.get("rmse_steady_m")
        ax_e.set_title(
            f"tracking error: RMSE {metrics['rmse_m'] * 100:.1f} cm"
            + (f", steady {steady * 100:.1f} cm" if steady is not None else "")
        )
    else:
        ax_e.set_title("tracking error")
    ax_e.legend(fontsize=8)

    ax_f.plot(t, a["wind_n"], "C3", lw=1.2, label="|F_hat| (companion)")
    ax_f.plot(t, a["wind_fx_n"], "C0", lw=0.8, label="F_hat x")
    ax_f.plot(t, a["wind_fy_n"], "C1", lw=0.8, label="F_hat y")
    if np.isfinite(a["true_wind_fx_n"]).any():
        ax_f.plot(t, np.hypot(a["true_wind_fx_n"], a["true_wind_fy_n"]), "k:", lw=1.2, label="|F| true (simulator)")
    threshold_lines(ax_f, warn, alarm)
    alarm_t = summary.get("outcome", {}).get("alarm_time_s")
    if alarm_t is not None and math.isfinite(alarm_t):
        ax_f.axvline(alarm_t, color="red", lw=0.8, label=f"alarm at {alarm_t:.1f} s")
    ax_f.set_xlabel("time since boot (s)")
    ax_f.set_ylabel("wind force (N, NED)")
    ax_f.grid(True, alpha=0.3)
    ax_f.legend(fontsize=7)
    ax_f.set_title("wind-force estimate")
    title = f"{summary.get('mission', '')} / {summary.get('controller', '')}: {folder.name}"
    fig.suptitle(title.strip(" /:"))
    fig.tight_layout()
    return save(fig, Path(out) if out else folder / "flight.png")
