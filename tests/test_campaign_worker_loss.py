"""A Dask worker killed mid-campaign: Dask runs its batch again elsewhere and every run is
recorded, the same as serially (docs/architecture.md#campaigns)."""

from __future__ import annotations

import os
import signal
import threading

import pytest

pytest.importorskip("dask.distributed")
pytest.importorskip("pyarrow")

from dask.distributed import Client, LocalCluster  # noqa: E402

from stwind_companion.campaign import engine, table  # noqa: E402
from stwind_companion.campaign.spec import load_campaign  # noqa: E402

# Six runs of one batch each (60 s of hover: long enough to be killed in the middle of).
CAMPAIGN = {
    "name": "worker-loss",
    "scenarios": ["hover"],
    "controllers": ["pid"],
    "grid": {"duration_s": 60.0, "wind_n": {"from": 0, "to": 5, "steps": 6}},
}


def _kill_a_busy_worker(address: str, killed: list, stop: threading.Event) -> None:
    """Once a worker is running a batch, SIGKILL its process (its nanny starts a new one)."""
    with Client(address) as client:
        while not stop.is_set():
            busy = [w for w, tasks in client.processing().items() if tasks]
            if busy:
                pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return
            stop.wait(0.01)


def _rows(out) -> dict:
    return {r["key"]: {k: v for k, v in r.items() if k != "wall_s"} for r in table.read_table(out).to_pylist()}


def test_a_worker_killed_mid_campaign_leaves_every_run_recorded(tmp_path):
    campaign = load_campaign("<worker-loss>", data=CAMPAIGN)
    assert len(engine.batches(list(campaign.runs), 2)) == len(campaign.runs) == 6
    killed: list[int] = []
    stop = threading.Event()
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        killer = threading.Thread(target=_kill_a_busy_worker, args=(cluster.scheduler_address, killed, stop))
        killer.start()
        try:
            summary = engine.run_campaign(campaign, tmp_path / "dask", scheduler=cluster.scheduler_address)
        finally:
            stop.set()
            killer.join()
    assert killed, "no worker was busy to be killed"
    assert summary["runs"] == 6 and summary["failed"] == 0
    serial = engine.run_campaign(campaign, tmp_path / "serial", serial=True)
    assert serial["failed"] == 0
    assert _rows(tmp_path / "dask") == _rows(tmp_path / "serial")
