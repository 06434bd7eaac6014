"""``tune`` (docs/architecture.md#campaigns): from deliberately detuned gains a short Optuna
study, its trials in parallel on a LocalCluster, finds gains that score clearly better on
the same runs, and writes them as a config file that loads."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("optuna")
pytest.importorskip("dask.distributed")

from stwind_companion.campaign import tune  # noqa: E402
from stwind_companion.config import load_config  # noqa: E402

# 3 hover runs of 7 s: the 2 s wind ramp from t = 5 s, three forces and directions.
CAMPAIGN = """
name: tune-test
scenarios: [hover]
controllers: [sta-observer]
grid:
  duration_s: 7.0
sample:
  method: lhs
  count: 3
  seed: 2
  dimensions:
    wind_n: [3, 6]
    wind_direction_deg: [0, 360]
"""

# Slow position loop, weak twisting term, and an observer bound L = 0.1 (the paper's
# kind of observer, which lags a 2 s ramp by seconds).
DETUNED = """
controller:
  horizontal: {kp: 0.6, k1: 0.2, k2: 0.02}
  observer: {gains_x: [1.392, 0.474, 0.11], gains_y: [1.392, 0.474, 0.11]}
"""


def test_short_study_beats_a_detuned_start(tmp_path):
    (tmp_path / "c.yaml").write_text(CAMPAIGN)
    (tmp_path / "detuned.yaml").write_text(DETUNED)
    (tmp_path / "companion.yaml").write_text("vehicle: {mass_kg: 1.05}\n")
    result = tune.tune(
        "paper-quad",
        tmp_path / "c.yaml",
        tmp_path / "out",
        config=tmp_path / "companion.yaml",
        trials=6,
        start=tmp_path / "detuned.yaml",
        metric="rmse_xy",
        seed=3,
        workers=2,
    )
    assert result["workers"] == 2 and len(result["trials"]) == 6
    assert result["trials"][0]["params"]["horizontal.kp"] == pytest.approx(0.6)  # trial 0 is the start
    assert result["trials"][0]["score"] == pytest.approx(result["start_score"], rel=1e-3)  # L-derived observer gains
    assert result["best_score"] < 0.5 * result["start_score"]
    assert result["defaults_score"] < result["start_score"]
    tuned = load_config(tmp_path / "out" / "gains.yaml")
    assert tuned.vehicle.mass_kg == 1.05  # the companion's config, with the gains on top
    best = result["best_params"]
    assert tuned.controller.horizontal.kp == pytest.approx(best["horizontal.kp"])
    assert tuned.controller.observer.gains_x[2] == pytest.approx(1.1 * best["observer.L"])
    study = json.loads((tmp_path / "out" / "study.json").read_text())
    assert study["best_score"] == result["best_score"] and len(study["trials"]) == 6
    assert (tmp_path / "out" / "trials.png").stat().st_size > 10_000


def test_score_penalises_lost_runs_chatter_and_saturation():
    ok = {"error": None, "lost": False, "rmse_xy": 0.01, "thrust_chatter": 0.0, "saturation_fraction": 0.0}
    assert tune.score_rows([ok] * 20, "rmse_xy")["score"] == pytest.approx(0.01)
    lost = dict(ok, lost=True)
    s = tune.score_rows([ok] * 19 + [lost], "rmse_xy")
    assert s["lost_fraction"] == 0.05 and s["score"] > 0.05
    chatter = tune.score_rows([dict(ok, thrust_chatter=0.02, saturation_fraction=0.1)] * 20, "rmse_xy")
    assert chatter["score"] == pytest.approx(0.01 + tune.CHATTER_WEIGHT_M * 0.02 + tune.SATURATION_WEIGHT_M * 0.1)
