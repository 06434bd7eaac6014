"""``stwind-companion tune``: the sta-observer's gains for one vehicle, by Optuna on small campaigns.

Each trial flies every run of a scoring campaign (``config/campaigns/tune-small.yaml``
by default: sampled winds, directions, mass and hover-throttle errors) with the trial's
gains, as one Dask task; several trials run at once on the cluster (one per worker),
Optuna's TPE sampler proposing the next as results come in. The objective, in metres:

    score = p95(metric) + LOST_PENALTY_M x lost fraction
            + CHATTER_WEIGHT_M x mean thrust chatter + SATURATION_WEIGHT_M x mean saturated fraction

with ``metric`` the steady RMSE by default (a lost or failed run counts LOST_PENALTY_M in
the percentile too), thrust chatter the RMS cycle-to-cycle thrust change over the weight,
and the saturated fraction the share of cycles at the tilt or thrust limit. The study
starts from the vehicle's gains (or ``--start``), scores them on the same runs, and
writes the best gains as a config file ``--config`` takes.
"""

from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path

import numpy as np
import yaml

from stwind_companion.campaign.simrun import run_batch
from stwind_companion.campaign.spec import CampaignError, deep_merge, load_campaign

log = logging.getLogger(__name__)

LOST_PENALTY_M = 1.0
CHATTER_WEIGHT_M = 0.5
SATURATION_WEIGHT_M = 0.2

SEARCH_SPACE: dict[str, tuple[float, float, bool]] = {
    # name: (low, high, log scale); ranges around docs/method.md's tuning, wide enough
    # for a vehicle whose inner loop is several times slower or faster
    "horizontal.kp": (0.5, 6.0, True),
    "horizontal.k1": (0.1, 5.0, True),
    "horizontal.k2": (0.01, 1.0, True),
    "horizontal.sat_eps_m_s": (0.02, 0.5, True),
    "observer.L": (0.1, 30.0, True),
    "altitude.lambda_z": (1.0, 5.0, False),
    "altitude.k1": (1.0, 10.0, True),
    "altitude.k2": (1.0, 10.0, True),
    "altitude.sat_eps_m_s": (0.05, 0.5, True),
}
OBSERVER_LAMBDAS = (3.0, 1.5, 1.1)
"""a_k = lambda_k L^(1/(3-k)): the observer's gains from its one bound L (docs/method.md#observer)."""


def observer_gains(L: float) -> list[float]:
    return [OBSERVER_LAMBDAS[0] * L ** (1.0 / 3.0), OBSERVER_LAMBDAS[1] * math.sqrt(L), OBSERVER_LAMBDAS[2] * L]


def gains_overrides(params: dict) -> dict:
    """Search-space values -> a ``controller:`` config section."""
    out: dict = {"horizontal": {}, "altitude": {}}
    for name, value in params.items():
        section, key = name.split(".")
        if name == "observer.L":
            gains = observer_gains(value)
            out["observer"] = {"gains_x": gains, "gains_y": list(gains)}
        else:
            out[section][key] = float(value)
    return {"controller": out}


def params_from_config(config) -> dict:
    """A config's gains as search-space values (L from the observer's a2), clipped into the ranges."""
    c = config.controller
    raw = {
        "horizontal.kp": c.horizontal.kp,
        "horizontal.k1": c.horizontal.k1,
        "horizontal.k2": c.horizontal.k2,
        "horizontal.sat_eps_m_s": c.horizontal.sat_eps_m_s,
        "observer.L": c.observer.gains_x[2] / OBSERVER_LAMBDAS[2],
        "altitude.lambda_z": c.altitude.lambda_z,
        "altitude.k1": c.altitude.k1,
        "altitude.k2": c.altitude.k2,
        "altitude.sat_eps_m_s": c.altitude.sat_eps_m_s,
    }
    return {k: float(min(max(v, SEARCH_SPACE[k][0]), SEARCH_SPACE[k][1])) for k, v in raw.items()}


def score_rows(rows: list[dict], metric: str) -> dict:
    """The objective of one trial's rows (module docstring), with its parts."""
    bad = [r["error"] is not None or bool(r["lost"]) for r in rows]
    values = np.array([LOST_PENALTY_M if b or r[metric] is None else r[metric] for r, b in zip(rows, bad)], float)
    ok = [r for r, b in zip(rows, bad) if not b]
    chatter = float(np.mean([r["thrust_chatter"] for r in ok])) if ok else 1.0
    saturation = float(np.mean([r["saturation_fraction"] for r in ok])) if ok else 1.0
    p95 = float(np.percentile(values, 95))
    lost = float(np.mean(bad))
    score = p95 + LOST_PENALTY_M * lost + CHATTER_WEIGHT_M * chatter + SATURATION_WEIGHT_M * saturation
    return {"score": score, "p95": p95, "lost_fraction": lost, "chatter": chatter, "saturation": saturation}


def evaluate(runs: list[dict], overrides: dict, metric: str) -> dict:
    """Fly the scoring runs with these overrides and score them (one Dask task per trial)."""
    t0 = time.perf_counter()
    result = score_rows(run_batch(runs, overrides), metric)
    result["wall_s"] = time.perf_counter() - t0
    return result


def _read_overrides(path: str | Path) -> dict:
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise CampaignError(f"{path}: cannot read: {exc}") from None
    if not isinstance(data, dict):
        raise CampaignError(f"{path}: top level must be a mapping of config sections")
    return data


def tune(
    vehicle: str | Path,
    campaign_file: str | Path,
    out: Path,
    config: str | Path | None = None,
    trials: int = 40,
    start: str | Path | None = None,
    metric: str = "rmse_steady",
    seed: int = 1,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
) -> dict:
    """Run the study; writes ``out/gains.yaml``, ``out/study.json`` and ``out/trials.png``.

    ``vehicle``: the simulated vehicle (a preset of ``config/vehicles/`` or a file, as
    ``sim --vehicle``); ``config``: the companion's config for it (its vehicle profile),
    which the gains file extends.
    """
    import optuna

    from stwind_companion.config import load_config

    if trials < 1:
        raise CampaignError(f"--trials must be >= 1, got {trials}")
    raw = yaml.safe_load(Path(campaign_file).read_text(encoding="utf-8"))
    if not isinstance(raw, dict):
        raise CampaignError(f"{campaign_file}: top level must be a mapping")
    if raw.get("controllers") not in (None, ["sta-observer"], "sta-observer"):
        raise CampaignError(
            f"{campaign_file}: controllers: tune searches the sta-observer's gains; give controllers: [sta-observer]"
        )
    companion = deep_merge(_read_overrides(config) if config else {}, raw.get("overrides") or {})
    raw = {
        **raw,
        "controllers": ["sta-observer"],
        "config": None,
        "overrides": companion,
        "vehicle": str(Path(vehicle).resolve()) if Path(vehicle).is_file() else str(vehicle),
    }
    campaign = load_campaign(campaign_file, data=raw)
    runs = list(campaign.runs)
    base = campaign.overrides

    def with_gains(gains: dict) -> dict:
        return {"config": deep_merge(base["config"], gains), "sitl": base["sitl"]}

    defaults_config = load_config(None, overrides=base["config"])
    start_overrides = with_gains(_read_overrides(start)) if start else base
    start_params = params_from_config(load_config(None, overrides=start_overrides["config"]))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    log.info("tune: %d trials of %d runs each (%s), metric p95 %s", trials, len(runs), campaign.name, metric)

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=max(2, min(10, trials // 3)))
    study = optuna.create_study(direction="minimize", sampler=sampler)
    study.enqueue_trial(start_params)
    space = {k: optuna.distributions.FloatDistribution(lo, hi, log=lg) for k, (lo, hi, lg) in SEARCH_SPACE.items()}
    records: list[dict] = []

    def overrides_of(trial) -> dict:
        return with_gains(gains_overrides(trial.params))

    def told(trial, result: dict) -> None:
        study.tell(trial, result["score"])
        records.append({"number": trial.number, "params": trial.params, **result})
        log.info(
            "tune: trial %d score %.4f (best %.4f), %d/%d",
            trial.number,
            result["score"],
            study.best_value,
            len(records),
            trials,
        )

    t0 = time.perf_counter()
    if serial:
        references = [evaluate(runs, o, metric) for o in (start_overrides, base)]
        for _ in range(trials):
            trial = study.ask(space)
            told(trial, evaluate(runs, overrides_of(trial), metric))
        workers_used = 1
    else:
        from dask.distributed import wait

        from stwind_companion.campaign.engine import _worker_count, dask_client

        with dask_client(scheduler, workers) as client:
            workers_used = _worker_count(client)
            reference_futures = [client.submit(evaluate, runs, o, metric, pure=False) for o in (start_overrides, base)]
            pending: dict = {}
            asked = 0
            while asked < trials or pending:
                while asked < trials and len(pending) < workers_used:
                    trial = study.ask(space)
                    pending[client.submit(evaluate, runs, overrides_of(trial), metric, pure=False)] = trial
                    asked += 1
                done = wait(list(pending), return_when="FIRST_COMPLETED").done
                for future in done:
                    told(pending.pop(future), future.result())
            references = [f.result() for f in reference_futures]
    wall = time.perf_counter() - t0
    best = study.best_trial
    best_overrides = gains_overrides(best.params)
    gains_file = out / "gains.yaml"
    header = (
        f"# Tuned by `stwind-companion tune --vehicle {vehicle}` on {campaign_file} ({len(runs)} runs per trial,\n"
        f"# {trials} trials): score {best.value:.4f} against {references[0]['score']:.4f} for the start and\n"
        f"# {references[1]['score']:.4f} for the config's own gains (p95 {metric} + penalties, m). The\n"
        f"# companion's config{f' {config}' if config else ''} with these gains on top: `--config {gains_file.name}`.\n"
    )
    gains_file.write_text(header + yaml.safe_dump(with_gains(best_overrides)["config"], sort_keys=False))
    load_config(gains_file)  # what is written must load
    summary = {
        "vehicle": str(vehicle),
        "config": str(config) if config else None,
        "campaign": str(campaign_file),
        "runs_per_trial": len(runs),
        "metric": metric,
        "best_score": best.value,
        "best_params": best.params,
        "best_gains": best_overrides["controller"],
        "start_score": references[0]["score"],
        "start": references[0],
        "start_params": start_params,
        "defaults_score": references[1]["score"],
        "defaults": references[1],
        "defaults_params": params_from_config(defaults_config),
        "trials": sorted(records, key=lambda r: r["number"]),
        "wall_s": wall,
        "workers": workers_used,
        "gains_file": str(gains_file),
    }
    summary["plot"] = str(plot_trials(summary, out / "trials.png"))
    (out / "study.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def plot_trials(summary: dict, path: Path) -> Path:
    from stwind_companion.figures import pyplot, save

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    numbers = [t["number"] for t in summary["trials"]]
    scores = [t["score"] for t in summary["trials"]]
    ax.plot(numbers, scores, "o", ms=4, label="trial")
    ax.plot(numbers, np.minimum.accumulate(scores), "-", label="best so far")
    ax.axhline(summary["start_score"], color="red", ls="--", lw=1, label=f"start {summary['start_score']:.4f}")
    ax.axhline(
        summary["defaults_score"],
        color="gray",
        ls=":",
        lw=1,
        label=f"the config's own gains {summary['defaults_score']:.4f}",
    )
    ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"score (p95 {summary['metric']} + penalties, m)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"tune: best {summary['best_score']:.4f}")
    fig.tight_layout()
    return save(fig, path)
