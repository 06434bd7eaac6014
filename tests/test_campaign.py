"""Campaigns (docs/architecture.md#campaigns): validation before any run, the same table
serially, on a LocalCluster of 2 worker processes and on a scheduler and a worker started
as separate processes, Ctrl-C and resume, a failing run, the report and replays."""

from __future__ import annotations

import dataclasses
import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("dask.distributed")
pytest.importorskip("pyarrow")

import pyarrow as pa  # noqa: E402
import pyarrow.compute as pc  # noqa: E402

from stwind_companion.campaign import engine, report, simrun, table  # noqa: E402
from stwind_companion.campaign.spec import CampaignError, load_campaign  # noqa: E402
from stwind_companion.cli import CommandError, main  # noqa: E402

# 36 runs of 3 s: the wind ramps in at 6 N/s from t = 0 (the wind-ramp scenario, which
# lands on the alarm), two directions, noise on with drawn seeds and mass errors.
SHORT = """
name: short
scenarios: [wind-ramp]
controllers: [sta-observer, pid, sta]
grid:
  duration_s: 3.0
  noise: true
  ramp_rate_n_s: 6.0
  wind_n: [0, 4, 8]
  wind_direction_deg: [0, 135]
sample:
  method: lhs
  count: 2
  seed: 3
  dimensions:
    mass_error: [-0.1, 0.1]
    seed: {integers: [1, 1000]}
"""


def write(tmp_path: Path, text: str, name: str = "c.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def short_file(tmp_path_factory) -> Path:
    return write(tmp_path_factory.mktemp("campaign"), SHORT)


@pytest.fixture(scope="module")
def serial_table(short_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    summary = engine.run_campaign(load_campaign(short_file), out, serial=True)
    return out, summary, table.read_table(out)


def compared(out: Path):
    return table.read_table(out).select(table.COMPARED)


# --- validation -------------------------------------------------------------------------

BAD = [
    ("scenarios: [hover]\ncontrollers: [pid]\nwind: 5\n", "wind", "unknown key"),
    ("scenarios: [hover]\ncontrollers: [pid]\ngrid: {wind_speed: [1, 2]}\n", "grid.wind_speed", "unknown dimension"),
    ("scenarios: [hover]\ncontrollers: [pid]\ngrid: {wind_n: []}\n", "grid.wind_n", "empty sweep"),
    ("scenarios: []\ncontrollers: [pid]\n", "scenarios", "empty sweep"),
    (
        "scenarios: [hover]\ncontrollers: [pid]\ngrid: {wind_n: {from: 8, to: 2, steps: 4}}\n",
        "grid.wind_n",
        "bad range",
    ),
    ("scenarios: [hover]\ncontrollers: [pid]\ngrid: {wind_n: [-1]}\n", "grid.wind_n[0]", "must lie within"),
    (
        "scenarios: [hover]\ncontrollers: [pid]\nsample: {count: 4, dimensions: {mass_error: [0.2, -0.2]}}\n",
        "sample.dimensions.mass_error",
        "bad range",
    ),
    (
        "scenarios: [hover]\ncontrollers: [pid]\nsample: {count: 0, dimensions: {mass_error: [0, 0.1]}}\n",
        "sample.count",
        ">= 1",
    ),
    (
        "scenarios: [hover]\ncontrollers: [pid]\nsample: {count: 2, dimensions: {}}\n",
        "sample.dimensions",
        "empty sweep",
    ),
    ("scenarios: [hover]\ncontrollers: [pid]\ngrid: {drop_rate: [0.1]}\n", "grid.drop_rate", "not supported"),
    ("scenarios: [hover]\ncontrollers: [pid]\ngrid: {latency_s: [0.05]}\n", "latency_s", "needs noise on"),
    ("scenarios: [paper-line]\ncontrollers: [pid]\ngrid: {gust_n: 2}\n", "gust_n", "force profile"),
    ("scenarios: [hover]\ncontrollers: [pidd]\n", "controllers[0]", "unknown controller"),
    (
        "scenarios: [hover]\ncontrollers: [pid]\noverrides: {controller: {horizontal: {kq: 1}}}\n",
        "controller.horizontal.kq",
        "unknown key",
    ),
    ("scenarios: [hover]\ncontrollers: [pid]\nvehicle: no-such-quad\n", "vehicle", "neither a preset"),
    (
        "scenarios: [hover]\ncontrollers: [pid]\nsitl_overrides: {sim: {noise: {position_std_m: -1}}}\n",
        "sim.noise.position_std_m",
        ">= 0",
    ),
]


@pytest.mark.parametrize("text,key,phrase", BAD, ids=[b[1] for b in BAD])
def test_bad_campaign_fails_naming_file_and_key(tmp_path, text, key, phrase):
    path = write(tmp_path, text)
    with pytest.raises(CampaignError) as err:
        load_campaign(path)
    assert str(path) in str(err.value) and key in str(err.value) and phrase in str(err.value)


def test_bad_campaign_cli_exits_2_before_any_run(tmp_path, capsys):
    path = write(tmp_path, "scenarios: [hover]\ncontrollers: [pid]\ngrid: {wind_n: []}\n")
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--serial"]) == 2
    assert "grid.wind_n: empty sweep" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_expansion_counts_and_stable_keys(short_file):
    a, b = load_campaign(short_file), load_campaign(short_file)
    assert len(a.runs) == 3 * 3 * 2 * 2
    assert [r["key"] for r in a.runs] == [r["key"] for r in b.runs]
    assert len({r["key"] for r in a.runs}) == len(a.runs)
    masses = sorted({r["mass_error"] for r in a.runs})
    assert len(masses) == 2 and masses[0] < 0.0 < masses[1]  # one draw in each half (Latin hypercube)


# --- execution ---------------------------------------------------------------------------


def test_serial_table_has_every_run_and_outcome(serial_table):
    out, summary, t = serial_table
    rows = t.to_pylist()
    assert t.num_rows == 36 and summary["failed"] == 0
    assert json.loads((out / "summary.json").read_text())["runs"] == 36
    by = {(r["controller"], r["wind_n"], r["wind_direction_deg"]): r for r in rows}
    calm = by[("sta-observer", 0.0, 0.0)]
    assert calm["outcome"] == "tracking" and calm["max_err"] < 0.05
    strong = by[("sta-observer", 8.0, 135.0)]
    assert strong["alarm_time_s"] is not None and 2.0 < strong["alarm_time_s"] < 2.5  # 6.5 N at 1.08 s, held 1 s
    assert strong["outcome"] == "alarm" and strong["detection_delay_s"] > 0.9 and not strong["missed_alarm"]
    assert strong["peak_force_true_n"] == pytest.approx(8.0, abs=0.01) and strong["alarm_level_n"] == pytest.approx(
        6.5, abs=1e-3
    )
    assert all(r["wall_s"] > 0 and r["sim_s"] == pytest.approx(3.0, abs=0.03) for r in rows)


def test_local_cluster_gives_the_serial_table(serial_table, short_file, tmp_path):
    out = tmp_path / "dask"
    summary = engine.run_campaign(load_campaign(short_file), out, workers=2)
    assert summary["workers"] == 2
    assert compared(out).equals(compared(serial_table[0]))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_separate_scheduler_and_worker_give_the_serial_table(serial_table, short_file, tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--no-dashboard",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_worker",
                    address,
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                    "--host",
                    "127.0.0.1",
                ],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        from dask.distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(1, timeout=60)
        out = tmp_path / "remote"
        campaign = load_campaign(short_file)
        subset = dataclasses.replace(campaign, runs=campaign.runs[::3])  # 12 of the 36: one worker
        summary = engine.run_campaign(subset, out, scheduler=address)
        assert summary["workers"] == 1 and summary["failed"] == 0 and summary["runs"] == 12
        keys = pa.array([r["key"] for r in subset.runs])
        serial = compared(serial_table[0]).filter(
            pc.is_in(pa.table({"k": serial_table[2].column("key")}).column("k"), keys)
        )
        assert compared(out).equals(serial)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_interrupt_keeps_finished_batches_and_resume_runs_only_the_rest(
    serial_table, short_file, tmp_path, monkeypatch
):
    out = tmp_path / "interrupted"
    calls = []
    real = engine.run_batch

    def batch_then_interrupt(runs, overrides):
        calls.append(len(runs))
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(runs, overrides)

    monkeypatch.setattr(engine, "run_batch", batch_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        engine.run_campaign(load_campaign(short_file), out, serial=True)
    kept = table.read_table(out).num_rows
    assert kept == calls[0] + calls[1] and json.loads((out / "summary.json").read_text())["interrupted"] is True
    monkeypatch.setattr(engine, "run_batch", real)
    with pytest.raises(CommandError, match="--resume"):
        engine.run_campaign(load_campaign(short_file), out, serial=True)
    summary = engine.run_campaign(load_campaign(short_file), out, serial=True, resume=True)
    assert summary["skipped_existing"] == kept and summary["this_session"]["runs"] == 36 - kept
    assert compared(out).equals(compared(serial_table[0]))


def test_a_run_that_raises_is_recorded_and_the_campaign_goes_on(short_file, tmp_path, monkeypatch):
    campaign = load_campaign(short_file)
    victim = campaign.runs[5]["key"]
    real = simrun.fly

    def fly(params, overrides):
        if params["key"] == victim:
            raise FloatingPointError("diverged")
        return real(params, overrides)

    monkeypatch.setattr(simrun, "fly", fly)
    small = dataclasses.replace(campaign, runs=campaign.runs[:8])
    summary = engine.run_campaign(small, tmp_path / "fail", serial=True)
    rows = {r["key"]: r for r in table.read_table(tmp_path / "fail").to_pylist()}
    assert summary["failed"] == 1 and len(rows) == 8
    assert rows[victim]["outcome"] == "error" and "FloatingPointError: diverged" in rows[victim]["error"]
    assert rows[victim]["mse_x"] is None
    assert all(r["error"] is None and r["mse_x"] is not None for k, r in rows.items() if k != victim)


def test_batches_keep_dask_overhead_small_and_shrink_at_the_end():
    runs = [{"duration_s": 40.0}] * 1000
    parts = engine.batches(runs, 2)
    sizes = [sum(r["duration_s"] for r in p) for p in parts]
    assert sum(len(p) for p in parts) == 1000
    slots = engine.TASKS_PER_WORKER * 2
    # full batches until the last slots x TARGET of work, then shrinking to single runs
    assert all(s >= engine.TARGET_TASK_SIM_S for s in sizes[: len(sizes) - 3 * slots])
    assert sizes == sorted(sizes, reverse=True) and sizes[-1] == 40.0
    assert len(parts) <= 1000 * 40.0 / engine.TARGET_TASK_SIM_S + 3 * slots
    # a small campaign: at least TASKS_PER_WORKER batches per worker, whole runs each
    few = engine.batches([{"duration_s": 40.0}] * 40, 2)
    assert len(few) >= slots and sum(len(p) for p in few) == 40


# --- report and replay ----------------------------------------------------------------------


def test_report_figures_and_replays(serial_table):
    out = serial_table[0]
    result = report.write_report(out, worst=3)
    assert [Path(f).name for f in result["figures"]] == ["errors.png", "outcomes.png", "alarms.png"]
    assert all(Path(f).stat().st_size > 10_000 for f in result["figures"])
    alarms = result["alarms"]["sta-observer"]
    assert (
        alarms["runs"] == 12 and alarms["false_alarms"] == 0 and alarms["missed"] == 0 and len(alarms["delays_s"]) >= 1
    )
    assert result["alarms"]["sta"]["missed"] is None  # no observer, no estimate to alarm on
    assert result["text"].count("campaign replay") == 3
    worst = result["worst"][0]
    row = next(r for r in table.read_table(out).to_pylist() if r["key"] == worst)
    again = report.replay(out, worst)
    assert again["metrics"]["mse_x"] == row["mse_x"] and again["metrics"]["max_err"] == row["max_err"]


def test_sim_command_of_a_default_run_replays_it(tmp_path, capsys):
    path = write(tmp_path, "scenarios: [hover]\ncontrollers: [sta-observer]\ngrid: {duration_s: 6.0, wind_n: 3.0}\n")
    out = tmp_path / "one"
    engine.run_campaign(load_campaign(path), out, serial=True)
    row = table.read_table(out).to_pylist()[0]
    report.write_report(out)
    command = report.sim_command(row, (out / "config.yaml", out / "vehicle.yaml"))
    assert command is not None and "--wind 3.0" in command
    assert main(command.split()[1:] + ["--json"]) == 0
    sim = json.loads(capsys.readouterr().out)["results"]["sta-observer"]
    assert sim["mse_y"] == row["mse_y"] and sim["max_err"] == row["max_err"]


def test_knobs_reach_the_plant():
    """Direction, gust, mass and hover-throttle errors, noise level and latency each change the flight."""
    from stwind_companion.campaign.spec import resolve
    from stwind_companion.simulation import get_scenario

    campaign = load_campaign("<knobs>", data={"scenarios": ["hover"], "controllers": ["sta-observer"]})

    def fly(**given):
        params = resolve(get_scenario("hover"), {"duration_s": 7.0, "wind_n": 3.0, **given}, "<knobs>", 1)
        params.update(scenario="hover", controller="sta-observer")
        run, _ = simrun.fly(params, campaign.overrides)
        return run

    north = fly(wind_direction_deg=0.0).force_true_n[-1]  # the ramp (5-7 s) nearly done
    assert north[0] == pytest.approx(3.0, abs=0.01) and abs(north[1]) < 1e-12
    east = fly()
    assert east.force_true_n[-1, 0] == 0.0 and east.force_true_n[-1, 1] == pytest.approx(3.0, abs=0.01)
    gust = fly(gust_n=2.0, gust_start_s=5.5, gust_duration_s=1.0).force_true_n
    assert gust[:, 1].max() > east.force_true_n[:, 1].max() + 0.4 and gust[-1, 1] == east.force_true_n[-1, 1]
    base_z = np.abs(east.position_ned[:, 2] - east.reference_ned[:, 2]).max()
    heavy, weak = fly(mass_error=0.1), fly(hover_throttle_error=-0.1)
    for run in (heavy, weak):  # both sink at first: more weight, or less thrust than commanded
        assert np.abs(run.position_ned[:, 2] - run.reference_ned[:, 2]).max() > 5 * base_z
    quiet, loud, late = (
        fly(noise=True, noise_scale=0.0),
        fly(noise=True, noise_scale=3.0),
        fly(noise=True, noise_scale=0.0, latency_s=0.05),
    )
    err = lambda r: float(np.sqrt(np.mean(np.sum((r.position_ned - r.reference_ned)[:, :2] ** 2, axis=1))))  # noqa: E731
    assert err(loud) > 3 * err(quiet) and err(late) > err(quiet)
