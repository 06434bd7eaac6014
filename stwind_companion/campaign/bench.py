"""The campaign engine's throughput against the single-run simulator (``stwind-companion bench``).

Simulated seconds per wall second per core: for the engine, the paper circle (40 s, as
the single run) flown as a campaign on a LocalCluster of one worker per core, from the
first task submitted to the last result (each worker's imports and config load
included), and with the cluster's start-up; for the simulator, the bench's own single
run. Their ratio is the engine's gain per core (1.0: the engine adds no speed of its
own, only cores; below 1: its overhead and the machine's other load).
"""

from __future__ import annotations

import os
import tempfile

from stwind_companion.campaign.engine import run_campaign
from stwind_companion.campaign.spec import load_campaign

RUN_S = 40.0
RUNS_PER_WORKER = 3


def bench_campaign(single_run_real_time_factor: float, workers: int | None = None) -> dict:
    workers = workers or os.cpu_count() or 1
    data = {
        "name": "bench",
        "scenarios": ["paper-circle"],
        "controllers": ["sta-observer"],
        "grid": {"duration_s": RUN_S, "wind_direction_deg": {"from": 0, "to": 300, "steps": RUNS_PER_WORKER * workers}},
    }
    campaign = load_campaign("<bench>", data=data)
    with tempfile.TemporaryDirectory(prefix="stwind-bench-campaign-") as out:
        summary = run_campaign(campaign, out, workers=workers)
    s = summary["this_session"]
    per_core = s["sim_s"] / s["compute_wall_s"] / summary["workers"]
    return {
        "runs": s["runs"],
        "workers": summary["workers"],
        "sim_seconds": s["sim_s"],
        "wall_seconds": summary["wall_s"],
        "compute_wall_seconds": s["compute_wall_s"],
        "sim_s_per_wall_s_per_core": per_core,
        "sim_s_per_wall_s_per_core_with_startup": s["sim_s_per_wall_s_per_core"],
        "busy_fraction": s["busy_fraction"],
        # inside the runs alone: below the single run's, the cores were shared (other load)
        "run_sim_s_per_wall_s": s["run_sim_s_per_wall_s"],
        "single_run_sim_s_per_wall_s": single_run_real_time_factor,
        "ratio": per_core / single_run_real_time_factor,
    }
