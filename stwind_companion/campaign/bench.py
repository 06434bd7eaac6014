"""The campaign engine's throughput against the single-run simulator (``stwind-companion bench``).

Simulated seconds per wall second per core. The engine: the paper circle (40 s, as the
single run) flown as a campaign on a LocalCluster of one worker per core, from the first
task submitted to the last result, after each worker has imported the simulator and
loaded its compiled kernels (:func:`~stwind_companion.campaign.simrun.prepare_worker`,
timed apart: a campaign pays it once per worker). The reference: the single-run
simulator with the plant in plain Python (``NUMBA_DISABLE_JIT=1``, in a child process),
the simulator as it ran before the plant had compiled kernels (the same operations, the
same results); the compiled single run is reported beside it. Their ratio is the
engine's gain per core.

Dask's overhead per run, as a percentage of a run's mean time, two ways: all of the
workers' time from the first task submitted to the last result that is not spent inside
runs (scheduling, transfer, result handling, and the idle tail while the last batches
finish: an upper bound), and, from Dask's task stream, only what Dask itself adds: the
gaps between one worker's tasks plus each task's time outside its runs.

On shared cores wall time also counts other processes' turns, so the same figures are
given per CPU second: the workers' CPU time over the campaign (Dask's own threads in
it) against the reference's.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

from dask.distributed import get_task_stream

from stwind_companion.campaign.engine import dask_client, run_campaign
from stwind_companion.campaign.simrun import prepare_worker
from stwind_companion.campaign.spec import load_campaign

RUN_S = 40.0
RUNS_PER_WORKER = 25
"""25 circles per worker (about 5 s): with 10 the start and the last batches' uneven end
were 5-8 % of the campaign's wall time, which a real campaign of hundreds of runs does not pay."""

_PLAIN_PYTHON_SINGLE_RUN = """
import json
from stwind_companion.bench import bench_simulator
from stwind_companion.config import load_config
from sitl.plant import jit
assert not jit.COMPILED
print(json.dumps(bench_simulator(load_config(None))))
"""


def bench_plain_python_simulator() -> dict:
    """:func:`~stwind_companion.bench.bench_simulator` in a child process with the plant in plain Python."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run(
        [sys.executable, "-c", _PLAIN_PYTHON_SINGLE_RUN], env=env, check=True, capture_output=True, text=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _cpu_seconds(client) -> float:
    return sum(client.run(time.process_time).values())


def _task_seconds(stream: list[dict]) -> tuple[float, float]:
    """(the tasks' compute time, the idle gaps between one worker's consecutive tasks), s."""
    per_worker: dict[str, list[tuple[float, float]]] = {}
    for task in stream:
        for part in task["startstops"]:
            if part["action"] == "compute":
                per_worker.setdefault(task["worker"], []).append((part["start"], part["stop"]))
    compute = gaps = 0.0
    for spans in per_worker.values():
        spans.sort()
        compute += sum(stop - start for start, stop in spans)
        gaps += sum(max(0.0, b[0] - a[1]) for a, b in zip(spans, spans[1:]))
    return compute, gaps


def bench_campaign(
    single_run: dict, workers: int | None = None, runs_per_worker: int = RUNS_PER_WORKER, run_s: float = RUN_S
) -> dict:
    """The engine's figures against ``single_run`` (the reference, as
    :func:`~stwind_companion.bench.bench_simulator` gives it)."""
    workers = workers or os.cpu_count() or 1
    data = {
        "name": "bench",
        "scenarios": ["paper-circle"],
        "controllers": ["sta-observer"],
        "grid": {"duration_s": run_s, "wind_direction_deg": {"from": 0, "to": 300, "steps": runs_per_worker * workers}},
    }
    campaign = load_campaign("<bench>", data=data)
    with tempfile.TemporaryDirectory(prefix="stwind-bench-campaign-") as out, dask_client(None, workers) as client:
        t0 = time.perf_counter()
        client.run(prepare_worker)
        prepare_s = time.perf_counter() - t0
        cpu0 = _cpu_seconds(client)
        with get_task_stream(client) as stream:
            summary = run_campaign(campaign, out, scheduler=client.scheduler.address)
        cpu = _cpu_seconds(client) - cpu0
        tasks = _task_seconds(stream.data)
    s = summary["this_session"]
    n = summary["workers"]
    per_core = s["sim_s"] / s["compute_wall_s"] / n
    run_wall = s["sim_s"] / s["run_sim_s_per_wall_s"]
    overhead_per_run = (s["compute_wall_s"] * n - run_wall) / s["runs"]
    return {
        "runs": s["runs"],
        "workers": n,
        "sim_seconds": s["sim_s"],
        "wall_seconds": summary["wall_s"],
        "compute_wall_seconds": s["compute_wall_s"],
        "worker_prepare_seconds": prepare_s,
        "sim_s_per_wall_s_per_core": per_core,
        "busy_fraction": s["busy_fraction"],
        # inside the runs alone: below the single run's, the cores were shared (other load)
        "run_sim_s_per_wall_s": s["run_sim_s_per_wall_s"],
        "run_wall_seconds_mean": run_wall / s["runs"],
        "dask_overhead_per_run_seconds": overhead_per_run,
        "dask_overhead_per_run_percent": 100.0 * overhead_per_run / (run_wall / s["runs"]),
        "dask_own_overhead_per_run_percent": 100.0 * (tasks[0] - run_wall + tasks[1]) / run_wall,
        "single_run_sim_s_per_wall_s": single_run["real_time_factor"],
        "ratio": per_core / single_run["real_time_factor"],
        "cpu_seconds": cpu,
        "sim_s_per_cpu_s": s["sim_s"] / cpu,
        "single_run_sim_s_per_cpu_s": single_run["sim_s_per_cpu_s"],
        "cpu_ratio": s["sim_s"] / cpu / single_run["sim_s_per_cpu_s"],
    }
