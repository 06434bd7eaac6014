"""The paper's figures from simulated runs: XY track vs reference (Fig. 3-5) and the
estimated vs true wind force over time (Fig. 6). matplotlib with the Agg backend."""

from __future__ import annotations

from pathlib import Path

from stwind_companion.figures import finish_map_axes, pyplot, save, threshold_lines


def plot_runs(runs, path: str | Path, title: str, alarm_levels_n: tuple[float, float] | None = None) -> Path:
    plt = pyplot()
    fig, (ax_xy, ax_f) = plt.subplots(1, 2, figsize=(13, 5.5))
    ref = runs[0].reference_ned
    ax_xy.plot(ref[:, 1], ref[:, 0], "k--", lw=1.2, label="reference")
    for run in runs:
        ax_xy.plot(run.position_ned[:, 1], run.position_ned[:, 0], lw=1.0, label=run.controller)
    finish_map_axes(ax_xy)

    truth = runs[0]
    ax_f.plot(truth.time_s, truth.force_true_n[:, 0], "k:", lw=1.0, label="F_x true")
    ax_f.plot(truth.time_s, truth.force_true_n[:, 1], "k--", lw=1.0, label="F_y true")
    for run in runs:
        if abs(run.force_estimate_n).max() > 0.0:
            ax_f.plot(run.time_s, run.force_estimate_n[:, 0], lw=0.9, label=f"F_x est ({run.controller})")
            ax_f.plot(run.time_s, run.force_estimate_n[:, 1], lw=0.9, label=f"F_y est ({run.controller})")
    if alarm_levels_n is not None:
        threshold_lines(ax_f, *alarm_levels_n)
    ax_f.set_xlabel("t (s)")
    ax_f.set_ylabel("wind force (N, NED)")
    ax_f.grid(True, alpha=0.3)
    ax_f.legend(fontsize=7)
    ax_f.set_title("estimated vs true wind force")
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)
