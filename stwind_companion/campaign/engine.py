"""Campaign execution: batches of runs as Dask tasks, results written as they arrive.

Dask (``dask.distributed``) does the scheduling: a ``LocalCluster`` with one worker
process per core by default, or any running cluster by its scheduler address. A task is
a batch of runs (:func:`~stwind_companion.campaign.simrun.run_batch`), sized so that a
task lasts long enough for Dask's per-task cost (milliseconds) to stay a small fraction
of it, while leaving several tasks per worker for balance and progress. ``serial=True``
runs the same batches in this process. Every finished batch becomes one Parquet part
(:mod:`~stwind_companion.campaign.table`); ``resume=True`` skips the keys already there;
Ctrl-C cancels what is pending and keeps what finished.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import time
from pathlib import Path

import numpy as np

from stwind_companion.campaign import table
from stwind_companion.campaign.simrun import OUTCOMES, run_batch
from stwind_companion.campaign.spec import Campaign
from stwind_companion.control.jit import COMPILE_ENV

log = logging.getLogger(__name__)

TASKS_PER_WORKER = 8
"""Batches per worker at least: enough for the load to even out and the progress to move."""
TARGET_TASK_SIM_S = 120.0
"""Simulated seconds a batch aims at (~0.5 s of wall with the plant compiled, ~3 s in
plain Python): Dask's few milliseconds per task are then under 1 % of it (``bench``
measures 0.4-0.6 %). Batches shrink towards the end (see :func:`batches`), never below one run."""
PROGRESS_PERIOD_S = 2.0
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.scheduler.work-stealing": False,
}
"""Dask's housekeeping slowed down for a cluster that runs on the campaign's own cores.

- Dask's profiler samples the running task's stack every 10 ms, each time taking the
  GIL from a simulation that never releases it: off, the runs go about 10 % faster.
- The event-loop tick (20 ms), system monitor (0.5 s) and memory monitor (0.1 s) run in
  the workers and, for the scheduler and the nannies, in this process, which shares the
  cores with the workers: at 1 s, 5 s and 1 s they still catch a blocked loop or a
  leaking worker, and this process's CPU time during a campaign halves (1.7-1.9 to
  0.9-1.3 s per 10 s on 2 cores; 6 % more simulated seconds per core, ``bench``).
- Work stealing moves queued tasks between workers; the scheduler already holds back
  what the workers cannot start (task queuing), so it only costs its periodic pass.
"""


def batches(runs: list[dict], workers: int) -> list[list[dict]]:
    """Contiguous batches of about TARGET_TASK_SIM_S each, or of the work still to cut over
    TASKS_PER_WORKER x workers where that is less: the batches shrink towards the end
    (guided self-scheduling), so that at the end no worker idles through most of a big
    batch while another finishes its last one (with 17 equal batches on 2 workers that
    was 5 % of the campaign's wall time)."""
    if not runs:
        return []
    remaining = sum(r["duration_s"] for r in runs)
    slots = TASKS_PER_WORKER * max(1, workers)
    out, current, acc = [], [], 0.0
    for r in runs:
        current.append(r)
        acc += r["duration_s"]
        if acc >= min(TARGET_TASK_SIM_S, remaining / slots):
            out.append(current)
            remaining -= acc
            current, acc = [], 0.0
    if current:
        out.append(current)
    return out


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None):
    """A Dask client: on ``scheduler`` if given, else on a LocalCluster of ``workers`` processes.

    The local workers run with Dask's housekeeping slowed down (LOCAL_CLUSTER_CONFIG) and
    with the controller core's kernels compiled (``STWIND_COMPILE=1``); a cluster given by
    address runs as its own configuration and environment say (the docs:
    docs/architecture.md#campaigns).
    """
    import dask
    from dask.distributed import Client, LocalCluster

    if not log.isEnabledFor(logging.DEBUG):  # the in-process scheduler's own INFO lines drown the progress
        logging.getLogger("distributed").setLevel(logging.WARNING)
    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    with (
        dask.config.set(LOCAL_CLUSTER_CONFIG),  # the nannies hand the workers this configuration
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
            worker_dashboard_address=None,
            env={COMPILE_ENV: "1"},  # the controller core compiled too (control/jit.py)
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def _worker_count(client) -> int:
    return max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))


class Progress:
    """Log lines: runs done, failed, elapsed and time left."""

    def __init__(self, name: str, total: int):
        self.name, self.total, self.done, self.failed = name, total, 0, 0
        self.t0 = time.perf_counter()
        self._last = -math.inf

    def add(self, rows: list[dict]) -> None:
        self.done += len(rows)
        self.failed += sum(1 for r in rows if r["error"] is not None)
        now = time.perf_counter()
        if now - self._last >= PROGRESS_PERIOD_S or self.done == self.total:
            self._last = now
            elapsed = now - self.t0
            left = elapsed / self.done * (self.total - self.done) if self.done else math.nan
            log.info(
                "campaign %s: %d/%d runs done, %d failed, %.0f s elapsed, %s left",
                self.name,
                self.done,
                self.total,
                self.failed,
                elapsed,
                _duration(left),
            )


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def run_campaign(
    campaign: Campaign,
    out: str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    serial: bool = False,
) -> dict:
    """Run (the rest of) a campaign into ``out``; returns the summary also written to ``out/summary.json``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    existing = table.done_keys(out)
    if existing and not resume:
        from stwind_companion.cli import CommandError

        raise CommandError(f"{out} already holds {len(existing)} runs: --resume to go on, or another --out")
    (out / "campaign.json").write_text(
        json.dumps(
            {"name": campaign.name, "path": campaign.path, "overrides": campaign.overrides}, indent=2, sort_keys=True
        )
        + "\n"
    )
    todo = [r for r in campaign.runs if r["key"] not in existing]
    log.info(
        "campaign %s: %d runs, %d already done, %d to run",
        campaign.name,
        len(campaign.runs),
        len(campaign.runs) - len(todo),
        len(todo),
    )
    t0 = time.perf_counter()
    interrupted = False
    workers_used = 1
    compute_wall = None
    try:
        if serial:
            progress = Progress(campaign.name, len(todo))
            for batch in batches(todo, 1):
                _store(out, campaign, run_batch(batch, campaign.overrides), progress)
            compute_wall = time.perf_counter() - t0
        else:
            with dask_client(scheduler, workers) as client:
                workers_used = _worker_count(client)
                compute_wall = _run_on_dask(client, campaign, out, todo, workers_used)
    except KeyboardInterrupt:
        interrupted = True
        log.warning("campaign %s interrupted: the finished runs are kept in %s (--resume goes on)", campaign.name, out)
    wall = time.perf_counter() - t0
    summary = summarize(out, campaign.name)
    summary.update(
        campaign_file=campaign.path,
        planned=len(campaign.runs),
        skipped_existing=len(campaign.runs) - len(todo),
        wall_s=wall,
        workers=workers_used,
        serial=serial,
        interrupted=interrupted,
    )
    new = [r for r in table.read_table(out).to_pylist() if r["key"] in {t["key"] for t in todo}]
    sim_s = sum(r["sim_s"] or 0.0 for r in new)
    run_wall = sum(r["wall_s"] or 0.0 for r in new)
    summary["this_session"] = {
        "runs": len(new),
        "sim_s": sim_s,
        "sim_s_per_wall_s_per_core": sim_s / wall / workers_used if wall > 0 else None,
        # from the first task submitted to the last result (no cluster start-up)
        "compute_wall_s": compute_wall,
        # what the workers spent inside runs, of the worker time from first submit to
        # last result: the rest is Dask (scheduling, transfer) and the idle tail
        "busy_fraction": run_wall / (compute_wall * workers_used) if compute_wall else None,
        "run_sim_s_per_wall_s": sim_s / run_wall if run_wall > 0 else None,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if interrupted:
        raise KeyboardInterrupt
    return summary


def _store(out: Path, campaign: Campaign, rows: list[dict], progress: Progress) -> None:
    for row in rows:
        row["campaign"] = campaign.name
    table.write_part(out, rows)
    progress.add(rows)


def _run_on_dask(client, campaign: Campaign, out: Path, todo: list[dict], workers: int) -> float:
    """Submit every batch, store results as they arrive; the wall time from submit to the last."""
    from dask.distributed import as_completed

    t0 = time.perf_counter()
    parts = batches(todo, workers)
    log.info(
        "campaign %s: %d batches on %d Dask workers (%s)", campaign.name, len(parts), workers, client.scheduler.address
    )
    futures = {client.submit(run_batch, batch, campaign.overrides, pure=False): batch for batch in parts}
    progress = Progress(campaign.name, len(todo))
    try:
        for future in as_completed(futures):
            try:
                rows = future.result()
            except Exception as exc:  # the task itself failed (a worker died): its runs are recorded as failed
                log.warning("batch of %d runs failed: %s", len(futures[future]), exc)
                rows = [
                    dict(r, outcome="error", error=f"task failed: {type(exc).__name__}: {exc}") for r in futures[future]
                ]
            _store(out, campaign, rows, progress)
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise
    return time.perf_counter() - t0


def _pct(values, q) -> float | None:
    a = np.asarray([v for v in values if v is not None], dtype=float)
    return float(np.percentile(a, q)) if a.size else None


def summarize(out: Path, name: str) -> dict:
    """Counts and percentiles of the whole table under ``out``."""
    rows = table.read_table(out).to_pylist()
    per = {}
    for c in sorted({r["controller"] for r in rows}):
        rs = [r for r in rows if r["controller"] == c]
        per[c] = {
            "runs": len(rs),
            "outcomes": {o: sum(1 for r in rs if r["outcome"] == o) for o in OUTCOMES},
            "false_alarms": sum(1 for r in rs if r["false_alarm"]),
            **{
                f"{m}_p{q}": _pct([r[m] for r in rs], q)
                for m in ("rmse_steady", "mse_x", "mse_y", "detection_delay_s")
                for q in (50, 95)
            },
        }
    return {
        "name": name,
        "runs": len(rows),
        "failed": sum(1 for r in rows if r["error"] is not None),
        "outcomes": {o: sum(1 for r in rows if r["outcome"] == o) for o in OUTCOMES},
        "controllers": per,
    }
