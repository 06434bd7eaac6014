"""``campaign report DIR``: the figures a user reads instead of the table, and the worst runs.

- ``errors.png``: steady RMSE and MSE (x + y) against the wind force per scenario and
  controller, median with 25-75 % and 5-95 % bands;
- ``outcomes.png``: per controller, a polar map of wind force (radius) x the direction
  it points to: tracking / alarm (still tracking) / alarm-landed / lost / error, the
  worst outcome of the runs at each point;
- ``alarms.png``: alarm delay after the true force crossed the alarm level, and counts
  of false alarms (an alarm with the true force never above the level) and missed ones;
- ``report.md``: the outcome counts and the worst runs, each with the command that
  replays it alone (``sim`` where its parameters are ``sim``'s, else ``campaign replay``).
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import numpy as np
import yaml

from stwind_companion.campaign import table
from stwind_companion.campaign.simrun import OUTCOMES, fly
from stwind_companion.campaign.spec import DIMENSIONS
from stwind_companion.figures import pyplot, save

OUTCOME_COLORS = {
    "tracking": "tab:green",
    "alarm": "tab:orange",
    "alarm-landed": "tab:blue",
    "lost": "tab:red",
    "error": "black",
}
WIND_BINS = 10
"""Sampled (continuous) wind forces are grouped into this many bins for the bands."""


def _rows(out: Path) -> list[dict]:
    rows = table.read_table(out).to_pylist()
    if not rows:
        raise FileNotFoundError(f"{out}: no campaign results (runs/part-*.parquet)")
    return rows


def _wind_groups(winds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(group centre per run, sorted centres): the grid's values, or bins of sampled ones."""
    values = np.unique(winds)
    if values.size <= 2 * WIND_BINS:
        return winds, values
    edges = np.linspace(winds.min(), winds.max(), WIND_BINS + 1)
    idx = np.clip(np.digitize(winds, edges) - 1, 0, WIND_BINS - 1)
    centres = 0.5 * (edges[:-1] + edges[1:])
    return centres[idx], centres


def plot_errors(rows: list[dict], path: Path) -> Path:
    plt = pyplot()
    scenarios = sorted({r["scenario"] for r in rows})
    fig, axes = plt.subplots(2, len(scenarios), figsize=(6 * len(scenarios), 8), squeeze=False)
    for j, scenario in enumerate(scenarios):
        rs = [r for r in rows if r["scenario"] == scenario and r["error"] is None]
        for i, (metric, label) in enumerate((("rmse_steady", "steady RMSE (m)"), ("mse_xy", "MSE x + y (m^2)"))):
            ax = axes[i][j]
            plotted = False
            for controller in sorted({r["controller"] for r in rs}):
                cr = [r for r in rs if r["controller"] == controller]
                vals = np.array(
                    [
                        (r["mse_x"] + r["mse_y"])
                        if metric == "mse_xy"
                        else (r[metric] if r[metric] is not None else np.nan)
                        for r in cr
                    ],
                    float,
                )
                group, centres = _wind_groups(np.array([r["wind_n"] for r in cr], float))
                stats = []
                for c in centres:
                    v = vals[(group == c) & np.isfinite(vals)]
                    stats.append(np.percentile(v, [5, 25, 50, 75, 95]) if v.size else [np.nan] * 5)
                s = np.array(stats)
                plotted = plotted or bool(np.any(s[:, 2] > 0))
                (line,) = ax.plot(centres, s[:, 2], marker="o", ms=3, label=controller)
                ax.fill_between(centres, s[:, 1], s[:, 3], color=line.get_color(), alpha=0.25, lw=0)
                ax.fill_between(centres, s[:, 0], s[:, 4], color=line.get_color(), alpha=0.1, lw=0)
            if plotted:
                ax.set_yscale("log")
            else:  # steady RMSE needs runs longer than the steady window
                ax.text(0.5, 0.5, f"no {metric} in these runs", transform=ax.transAxes, ha="center")
            ax.set_xlabel("wind force (N)")
            ax.set_ylabel(label)
            ax.grid(True, which="both", alpha=0.3)
            ax.set_title(f"{scenario}: median, 25-75 %, 5-95 %")
            ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, path)


def plot_outcomes(rows: list[dict], path: Path) -> Path:
    plt = pyplot()
    controllers = sorted({r["controller"] for r in rows})
    fig = plt.figure(figsize=(4.5 * len(controllers), 5))
    rank = {o: i for i, o in enumerate(OUTCOMES)}
    for j, controller in enumerate(controllers):
        ax = fig.add_subplot(1, len(controllers), j + 1, projection="polar")
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(-1)  # clockwise from north, as the wind direction
        worst: dict[tuple, str] = {}
        for r in rows:
            if r["controller"] == controller:
                cell = (round(r["wind_n"], 6), round(r["wind_direction_deg"] % 360.0, 6))
                if cell not in worst or rank[r["outcome"]] > rank[worst[cell]]:
                    worst[cell] = r["outcome"]
        for outcome in OUTCOMES:
            cells = [c for c, o in worst.items() if o == outcome]
            if cells:
                ax.scatter(
                    np.radians([c[1] for c in cells]),
                    [c[0] for c in cells],
                    s=22,
                    c=OUTCOME_COLORS[outcome],
                    label=f"{outcome} ({len(cells)})",
                )
        ax.set_title(f"{controller}\nwind force (N) x direction it points to", fontsize=9)
        ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(-0.15, -0.22))
    fig.tight_layout()
    return save(fig, path)


def alarm_counts(rows: list[dict]) -> dict:
    """Per controller: alarm delays (s), false alarms, missed alarms (the true force above the
    level longer than the alarm's hold, no alarm; None for controllers without an observer:
    they have no estimate to alarm on)."""
    out = {}
    for controller in sorted({r["controller"] for r in rows}):
        rs = [r for r in rows if r["controller"] == controller and r["error"] is None]
        out[controller] = {
            "delays_s": [r["detection_delay_s"] for r in rs if r["detection_delay_s"] is not None],
            "false_alarms": sum(1 for r in rs if r["false_alarm"]),
            "missed": sum(1 for r in rs if r["missed_alarm"]) if controller.endswith("observer") else None,
            "runs": len(rs),
        }
    return out


def plot_alarms(counts: dict, path: Path) -> Path:
    plt = pyplot()
    fig, (ax_d, ax_c) = plt.subplots(1, 2, figsize=(12, 4.5))
    names = list(counts)
    delays = [counts[c]["delays_s"] or [np.nan] for c in names]
    ax_d.boxplot(delays, showfliers=True)
    ax_d.set_xticks(range(1, len(names) + 1), names, rotation=20)
    ax_d.set_ylabel("alarm delay after the true force crossed the level (s)")
    ax_d.grid(True, alpha=0.3)
    ax_d.set_title("alarm delay")
    x = np.arange(len(names))
    ax_c.bar(x - 0.2, [counts[c]["false_alarms"] for c in names], 0.4, label="false alarms")
    ax_c.bar(
        x + 0.2,
        [counts[c]["missed"] or 0 for c in names],
        0.4,
        label="missed (true force above the level past the hold, no alarm)",
    )
    ax_c.set_xticks(x, names, rotation=20)
    ax_c.set_ylabel("runs")
    ax_c.legend(fontsize=8)
    ax_c.set_title("false and missed alarms")
    fig.tight_layout()
    return save(fig, path)


def _badness(r: dict) -> tuple:
    """Sort key, worst first: errors, lost, then the largest steady (else overall) error."""
    err = r["rmse_steady"] if r["rmse_steady"] is not None else (r["rmse_xy"] or 0.0)
    return (r["outcome"] == "error", bool(r["lost"]), err)


def _m(value: float | None) -> str:
    return "-" if value is None else f"{value:.3g} m"


def sim_command(r: dict, config_files: tuple[Path, Path]) -> str | None:
    """The ``sim`` command flying this run alone, when its parameters are all ``sim``'s
    (``config_files``: the companion's config and the simulated vehicle, :func:`write_configs`)."""
    from stwind_companion.simulation import get_scenario

    scenario = get_scenario(r["scenario"])
    base = scenario.make_wind(scenario.default_wind_n)
    defaults = {n: d.default for n, d in DIMENSIONS.items() if d.default is not None}
    for name, value in defaults.items():
        if name in ("gust_shape", "gust_start_s", "gust_duration_s") and not r["gust_n"]:
            continue
        if r[name] != value:
            return None
    own = (
        r["wind_model"] == ("air" if base.kind == "air" else "force")
        and r["ramp_rate_n_s"] is None
        and r["turbulence"] == (1.0 if base.turbulence else 0.0)
        and r["land_on_alarm"] == scenario.land_on_alarm
    )
    if not own:
        return None
    args = [
        "stwind-companion",
        "sim",
        "--scenario",
        r["scenario"],
        "--wind",
        repr(r["wind_n"]),
        "--controllers",
        r["controller"],
        "--noise" if r["noise"] else "--no-noise",
        "--seed",
        str(r["seed"]),
        "--duration",
        repr(r["duration_s"]),
        "--config",
        str(config_files[0]),
        "--vehicle",
        str(config_files[1]),
    ]
    return shlex.join(args)


def write_configs(out: Path, overrides: dict) -> tuple[Path, Path]:
    """The campaign's two configs as files ``sim`` takes: ``--config`` and ``--vehicle``."""
    files = (out / "config.yaml", out / "vehicle.yaml")
    for path, key, what in zip(files, ("config", "sitl"), ("companion's config", "simulated vehicle")):
        path.write_text(
            f"# The campaign's {what}, for `stwind-companion sim`.\n" + yaml.safe_dump(overrides[key], sort_keys=True)
        )
    return files


def write_report(out: Path, worst: int = 10) -> dict:
    out = Path(out)
    rows = _rows(out)
    meta = json.loads((out / "campaign.json").read_text())
    config_files = write_configs(out, meta["overrides"])
    figures = [plot_errors(rows, out / "errors.png"), plot_outcomes(rows, out / "outcomes.png")]
    counts = alarm_counts(rows)
    figures.append(plot_alarms(counts, out / "alarms.png"))
    lines = [
        f"# Campaign {meta['name']}: {len(rows)} runs",
        "",
        "| controller | runs | "
        + " | ".join(OUTCOMES)
        + " | steady RMSE p50 / p95 (m) | false alarms | missed alarms | alarm delay median (s) |",
        "|---" * (len(OUTCOMES) + 6) + "|",
    ]
    for c, k in counts.items():
        rs = [r for r in rows if r["controller"] == c]
        steady = np.array([r["rmse_steady"] for r in rs if r["rmse_steady"] is not None], float)
        p = f"{np.percentile(steady, 50):.4f} / {np.percentile(steady, 95):.4f}" if steady.size else "-"
        delay = f"{np.median(k['delays_s']):.2f}" if k["delays_s"] else "-"
        lines.append(
            f"| {c} | {len(rs)} | "
            + " | ".join(str(sum(1 for r in rs if r["outcome"] == o)) for o in OUTCOMES)
            + f" | {p} | {k['false_alarms']} | {'-' if k['missed'] is None else k['missed']} | {delay} |"
        )
    lines += ["", f"## Worst {worst} runs", ""]
    ranked = sorted(rows, key=_badness, reverse=True)[:worst]
    for i, r in enumerate(ranked, 1):
        varied = ", ".join(
            f"{n} {r[n]}" for n in DIMENSIONS if r[n] != DIMENSIONS[n].default and DIMENSIONS[n].default is not None
        )
        lines.append(
            f"{i}. `{r['key']}` {r['scenario']} / {r['controller']}, wind {r['wind_n']:.2f} N, {r['outcome']}: "
            f"steady RMSE {_m(r['rmse_steady'])}, max error {_m(r['max_err'])}"
            + (f"; {varied}" if varied else "")
            + (f"; error: {r['error'].splitlines()[0]}" if r["error"] else "")
        )
        lines.append(
            f"   - `{shlex.join(['stwind-companion', 'campaign', 'replay', str(out), r['key'], '--plot', f'worst-{i}.png'])}`"
        )
        command = sim_command(r, config_files)
        if command:
            lines.append(f"   - `{command}`")
    lines += ["", "Figures: " + ", ".join(p.name for p in figures)]
    text = "\n".join(lines) + "\n"
    (out / "report.md").write_text(text)
    return {"text": text, "figures": [str(p) for p in figures], "alarms": counts, "worst": [r["key"] for r in ranked]}


def replay(out: Path, key: str, plot: str | None = None) -> dict:
    """Fly one run of the table again, alone; its metrics are the table's (runs are deterministic)."""
    from stwind_companion.simulation import compute_metrics

    out = Path(out)
    rows = [r for r in table.read_table(out).to_pylist() if r["key"] == key]
    if not rows:
        from stwind_companion.cli import CommandError

        raise CommandError(f"{out}: no run with key {key}")
    meta = json.loads((out / "campaign.json").read_text())
    params = {k: rows[0][k] for k in ("key", "scenario", "controller", "config_id", *DIMENSIONS)}
    run, _ = fly(params, meta["overrides"])
    metrics = compute_metrics(
        run, run.alarm_levels_n[1], has_observer=params["controller"].endswith("observer")
    ).to_dict()
    result = {"params": params, "metrics": metrics}
    if plot:
        from stwind_companion.simulation.plotting import plot_runs

        result["plot"] = str(
            plot_runs([run], plot, f"{params['scenario']} / {params['controller']}, run {key}", run.alarm_levels_n)
        )
    return result
