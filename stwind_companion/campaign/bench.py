"""The campaign engine's throughput against the single-run simulator (``stwind-companion bench``).

Simulated seconds per wall second per core. The engine: the paper circle (40 s, as the
single run) flown as a campaign on a LocalCluster of one worker per core, from the first
task submitted to the last result, after each worker has imported the simulator and
loaded its compiled kernels, the plant's and the controller core's
(:func:`~stwind_companion.campaign.simrun.prepare_worker`, timed apart: a campaign pays
it once per worker). The reference: the single-run simulator in plain Python
(``NUMBA_DISABLE_JIT=1``, in a child process), the simulator as it ran before it had
compiled kernels (the same operations, the same results, at the same speed); the single
run with the plant compiled (the controller core is not, in ``bench``'s own process) is
reported beside it. Their ratio is the engine's gain per core.

The machine's speed can move by tens of percent between one measurement and the next
(a shared 2-core VM), so the ratio is taken in ROUNDS rounds on the same cluster, each
against the reference measured just before and just after it by the same reference
process; the figures are the round with the median ratio, and every round is listed. Both
sides are sustained rates: the reference over its 3 circles, the campaign over its runs.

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
import logging
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

from dask.distributed import get_task_stream

from stwind_companion.campaign.engine import dask_client, run_campaign
from stwind_companion.campaign.simrun import prepare_worker
from stwind_companion.campaign.spec import load_campaign

log = logging.getLogger(__name__)

RUN_S = 40.0
RUNS_PER_WORKER = 25
"""25 circles per worker (about 5 s): with 10 the start and the last batches' uneven end
were 5-8 % of the campaign's wall time, which a real campaign of hundreds of runs does not pay."""

ROUNDS = 3
"""Campaign rounds per ``bench``, each between two reference measurements (the median is reported)."""

_PLAIN_PYTHON_SINGLE_RUN = """
import json
import sys
from stwind_companion.bench import bench_simulator
from stwind_companion.config import load_config
from sitl.plant import jit
from stwind_companion.control import jit as control_jit
assert not jit.COMPILED and not control_jit.COMPILED
config = load_config(None)
sim_seconds, repeats = float(sys.argv[1]), int(sys.argv[2])
for _ in sys.stdin:
    print(json.dumps(bench_simulator(config, sim_seconds, repeats)), flush=True)
"""


class PlainPythonSimulator:
    """:func:`~stwind_companion.bench.bench_simulator` with the plant in plain Python, in a
    child process started once and measured on each call (a context manager)."""

    def __init__(self, sim_seconds: float = RUN_S, repeats: int = 3):
        self.sim_seconds, self.repeats = sim_seconds, repeats

    def __enter__(self) -> PlainPythonSimulator:
        env = dict(os.environ, NUMBA_DISABLE_JIT="1")
        self._child = subprocess.Popen(
            [sys.executable, "-c", _PLAIN_PYTHON_SINGLE_RUN, str(self.sim_seconds), str(self.repeats)],
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        return self

    def __call__(self) -> dict:
        self._child.stdin.write("\n")
        self._child.stdin.flush()
        line = self._child.stdout.readline()
        if not line:
            raise RuntimeError(f"the plain-Python reference process ended (exit code {self._child.wait()})")
        return json.loads(line)

    def __exit__(self, *exc) -> None:
        self._child.stdin.close()
        self._child.wait(timeout=30)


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
    reference: Callable[[], dict],
    rounds: int = ROUNDS,
    workers: int | None = None,
    runs_per_worker: int = RUNS_PER_WORKER,
    run_s: float = RUN_S,
) -> dict:
    """The engine's figures against ``reference()`` (the single run, as
    :func:`~stwind_companion.bench.bench_simulator` gives it), called before the first
    round and after each: the round with the median ratio, with ``rounds`` listing every
    round's figures."""
    workers = workers or os.cpu_count() or 1
    data = {
        "name": "bench",
        "scenarios": ["paper-circle"],
        "controllers": ["sta-observer"],
        "grid": {"duration_s": run_s, "wind_direction_deg": {"from": 0, "to": 300, "steps": runs_per_worker * workers}},
    }
    campaign = load_campaign("<bench>", data=data)
    with dask_client(None, workers) as client:
        t0 = time.perf_counter()
        compiled = client.run(prepare_worker)
        prepare_s = time.perf_counter() - t0
        log.info("workers' kernels: %s", sorted({tuple(sorted(c.items())) for c in compiled.values()}))
        references = [reference()]
        per_round = []
        for i in range(rounds):
            figures = _campaign_round(client, campaign)
            references.append(reference())
            figures.update(_against(figures, references[-2:]))
            log.info(
                "bench round %d/%d: ratio %.2f (per CPU second %.2f)",
                i + 1,
                rounds,
                figures["ratio"],
                figures["cpu_ratio"],
            )
            per_round.append(figures)
    median = sorted(per_round, key=lambda r: r["ratio"])[(rounds - 1) // 2]
    kernels = {k: all(c[k] for c in compiled.values()) for k in ("plant_compiled", "controller_compiled")}
    return {**median, "worker_prepare_seconds": prepare_s, "workers_compiled": kernels, "rounds": per_round}


def _against(figures: dict, references: list[dict]) -> dict:
    """The round's ratios against the mean of the references measured just before and
    just after it (a drift of the machine's speed over the round cancels to first order)."""
    wall = sum(r["real_time_factor"] for r in references) / len(references)
    cpu = sum(r["sim_s_per_cpu_s"] for r in references) / len(references)
    return {
        "single_run_sim_s_per_wall_s": wall,
        "ratio": figures["sim_s_per_wall_s_per_core"] / wall,
        "single_run_sim_s_per_cpu_s": cpu,
        "cpu_ratio": figures["sim_s_per_cpu_s"] / cpu,
    }


def _campaign_round(client, campaign) -> dict:
    with tempfile.TemporaryDirectory(prefix="stwind-bench-campaign-") as out:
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
        "sim_s_per_wall_s_per_core": per_core,
        "busy_fraction": s["busy_fraction"],
        # inside the runs alone: below the single run's, the cores were shared (other load)
        "run_sim_s_per_wall_s": s["run_sim_s_per_wall_s"],
        "run_wall_seconds_mean": run_wall / s["runs"],
        "dask_overhead_per_run_seconds": overhead_per_run,
        "dask_overhead_per_run_percent": 100.0 * overhead_per_run / (run_wall / s["runs"]),
        "dask_own_overhead_per_run_percent": 100.0 * (tasks[0] - run_wall + tasks[1]) / run_wall,
        "cpu_seconds": cpu,
        "sim_s_per_cpu_s": s["sim_s"] / cpu,
    }
