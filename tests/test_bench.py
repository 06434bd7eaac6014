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


def test_single_run_figures_are_over_all_repeats():
    single = bench_simulator(load_config(None), sim_seconds=2.0, repeats=2)
    assert single["sim_seconds"] == 4.0
    assert single["real_time_factor"] == pytest.approx(4.0 / single["wall_seconds"])
    assert single["fastest_real_time_factor"] >= single["real_time_factor"]
    assert single["sim_s_per_cpu_s"] == pytest.approx(4.0 / single["cpu_seconds"])
    assert 0.0 < single["cpu_seconds"] <= single["wall_seconds"] * 1.05 + 0.01  # one thread, no more CPU than wall


def test_campaign_figures_follow_from_the_runs():
    pytest.importorskip("dask.distributed")
    from stwind_companion.campaign.bench import bench_campaign

    references = iter([60.0, 20.0, 10.0])
    calls = []

    def reference():  # before the first round and after each
        calls.append(next(references))
        return {"real_time_factor": calls[-1], "sim_s_per_cpu_s": 40.0}

    c = bench_campaign(reference, rounds=2, workers=2, runs_per_worker=2, run_s=3.0)
    assert calls == [60.0, 20.0, 10.0] and len(c["rounds"]) == 2
    # each round against the mean of its neighbours
    assert [r["single_run_sim_s_per_wall_s"] for r in c["rounds"]] == [40.0, 15.0]
    # the lower median of two rounds: the round against 40x (its ratio is 3/8 of the other's, give or take the machine)
    assert c == {
        **min(c["rounds"], key=lambda r: r["ratio"]),
        "rounds": c["rounds"],
        "worker_prepare_seconds": c["worker_prepare_seconds"],
        # the local workers run the plant and the controller core compiled
        "workers_compiled": {"plant_compiled": True, "controller_compiled": True},
    }
    assert (c["runs"], c["workers"]) == (4, 2)
    assert c["sim_seconds"] == pytest.approx(4 * 3.0, abs=0.05)  # each run's last row is at 3 s
    assert c["sim_s_per_wall_s_per_core"] == pytest.approx(c["sim_seconds"] / c["compute_wall_seconds"] / 2)
    assert c["ratio"] == pytest.approx(c["sim_s_per_wall_s_per_core"] / c["single_run_sim_s_per_wall_s"])
    assert c["cpu_ratio"] == pytest.approx(c["sim_seconds"] / c["cpu_seconds"] / 40.0)
    assert 0.0 < c["busy_fraction"] <= 1.0
    # the workers' time outside runs, per run: never negative, and an upper bound of Dask's own share
    assert c["dask_overhead_per_run_seconds"] >= 0.0
    assert 0.0 <= c["dask_own_overhead_per_run_percent"] <= c["dask_overhead_per_run_percent"] + 1e-9
    assert all(math.isfinite(v) for r in c["rounds"] for v in r.values() if isinstance(v, float))


def test_plain_python_reference_runs_uncompiled_in_a_child_process():
    pytest.importorskip("dask.distributed")
    from stwind_companion.campaign.bench import PlainPythonSimulator

    with PlainPythonSimulator(sim_seconds=1.0, repeats=1) as reference:
        first, second = reference(), reference()  # the same process (it asserts its plant is uncompiled), twice
    for r in (first, second):
        assert r["sim_seconds"] == 1.0 and r["real_time_factor"] == pytest.approx(1.0 / r["wall_seconds"])
