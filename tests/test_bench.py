"""``stwind-companion bench``'s figures are consistent (what they are computed from), never timed.

The speed targets are met in the benchmark itself (README, docs/architecture.md#campaigns);
these tests fly tiny versions of it and check that every figure is what it says: the
simulated seconds flown, the per-core rate from them, the ratio against the reference, and
Dask's overhead as the share of the workers' time outside runs.
"""

from __future__ import annotations

import math

import pytest

from stwind_companion.bench import bench_simulator
from stwind_companion.config import load_config


def test_single_run_figures_are_the_fastest_repeat():
    single = bench_simulator(load_config(None), sim_seconds=2.0, repeats=2)
    assert single["sim_seconds"] == 2.0
    assert single["real_time_factor"] == pytest.approx(2.0 / single["wall_seconds"])
    assert single["sim_s_per_cpu_s"] == pytest.approx(2.0 / single["cpu_seconds"])
    assert 0.0 < single["cpu_seconds"] <= single["wall_seconds"] * 1.05 + 0.01  # one thread, no more CPU than wall


def test_campaign_figures_follow_from_the_runs():
    pytest.importorskip("dask.distributed")
    from stwind_companion.campaign.bench import bench_campaign

    reference = {"real_time_factor": 40.0, "sim_s_per_cpu_s": 40.0}
    c = bench_campaign(reference, workers=2, runs_per_worker=2, run_s=3.0)
    assert (c["runs"], c["workers"]) == (4, 2)
    assert c["sim_seconds"] == pytest.approx(4 * 3.0, abs=0.05)  # each run's last row is at 3 s
    assert c["sim_s_per_wall_s_per_core"] == pytest.approx(c["sim_seconds"] / c["compute_wall_seconds"] / 2)
    assert c["ratio"] == pytest.approx(c["sim_s_per_wall_s_per_core"] / 40.0)
    assert c["cpu_ratio"] == pytest.approx(c["sim_seconds"] / c["cpu_seconds"] / 40.0)
    assert 0.0 < c["busy_fraction"] <= 1.0
    # the workers' time outside runs, per run: never negative, and an upper bound of Dask's own share
    assert c["dask_overhead_per_run_seconds"] >= 0.0
    assert 0.0 <= c["dask_own_overhead_per_run_percent"] <= c["dask_overhead_per_run_percent"] + 1e-9
    assert all(math.isfinite(v) for v in c.values() if isinstance(v, float))
