"""``stwind-companion bench``: speed figures, measured (never asserted in unit tests).

- each controller's ``update()``: median and p99 in microseconds, on a state sequence
  from a real closed-loop run (so the laws take their real branches);
- the in-process simulator's speed as a multiple of real time (paper-circle, 5 N), with
  the plant compiled (numba, the ``campaign`` extra) and in plain Python, and the
  campaign engine's per core against the plain-Python single run (in rounds, each against
  the reference measured just before and just after it), with Dask's overhead per run (with the
  ``campaign`` extra installed; :mod:`stwind_companion.campaign.bench`);
- the companion's loop latency, telemetry received -> setpoint sent, over loopback
  (:func:`stwind_companion.app.latency.measure_loop_latency`);
- ``replay`` speed in seconds per minute of flight, on the given logs (default: the
  real ArduCopter SITL logs of the replay tests, ``tests/data/arducopter-sitl``, in a
  checkout of the repository).
"""

from __future__ import annotations

import importlib.util
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

from stwind_companion.config import CONTROLLER_NAMES, load_config

log = logging.getLogger(__name__)


def register(sub) -> None:
    p = sub.add_parser("bench", help="controller update latency and simulator speed")
    p.add_argument("--config", default=None)
    p.add_argument("--samples", type=int, default=20000, help="update() calls per controller")
    p.add_argument("--latency-samples", type=int, default=2000, help="setpoints timed for the loop latency")
    p.add_argument(
        "--logs", nargs="*", default=None, help="flight logs for the replay speed (default: shared SITL logs)"
    )
    p.add_argument("--json", action="store_true")
    p.add_argument(
        "--compare-autopilots",
        action="store_true",
        help="fly the circle on the fake and the real ArduCopter SITL and compare (stwind_companion.compare)",
    )
    p.add_argument(
        "--arducopter", default=None, metavar="PATH", help="the real SITL binary (default: $STWIND_ARDUCOPTER)"
    )
    p.add_argument(
        "--winds", default="0,5,9.2", metavar="M_S,...", help="SIM_WIND_SPD values to compare (from 270 deg)"
    )
    p.add_argument(
        "--preset", default=None, metavar="FILE", help="the fake's vehicle preset (default: SITL's 3 kg + frame)"
    )
    p.add_argument("--speedup", type=float, default=5.0, help="simulation speed-up of both autopilots")
    p.add_argument("--seed", type=int, default=1, help="the fake's noise seed")
    p.set_defaults(func=main)


def default_logs() -> list[Path]:
    from stwind_companion.replay.bench import REPOSITORY_LOGS

    return sorted(REPOSITORY_LOGS.glob("*/00000001.BIN")) + sorted(REPOSITORY_LOGS.glob("*/flight.tlog"))


def _percentiles_us(samples_s: list[float]) -> dict:
    a = np.asarray(samples_s) * 1e6
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99)), "n": int(a.size)}


def bench_controllers(config, samples: int) -> dict:
    """Time update() of each controller over states replayed from a closed-loop run."""
    from stwind_companion.control import VehicleState, make_controller
    from stwind_companion.simulation import get_scenario, run_scenario

    run = run_scenario(config, get_scenario("paper-circle"), "sta-observer", wind_n=5.0, duration_s=20.0)
    states = [
        VehicleState(float(t), tuple(p), tuple(v), *map(float, att))
        for t, p, v, att in zip(run.time_s, run.position_ned, run.velocity_ned, run.attitude_rad)
    ]
    traj = get_scenario("paper-circle").make_trajectory()
    refs = [traj.reference(s.time_s) for s in states]
    clock = time.perf_counter
    out = {}
    for name in CONTROLLER_NAMES:
        ctl = make_controller(name, config)
        timings = []
        i = 0
        while len(timings) < samples:
            if i == len(states):
                ctl.reset()
                i = 0
            t0 = clock()
            ctl.update(states[i], refs[i], 0.02)
            timings.append(clock() - t0)
            i += 1
        out[name] = _percentiles_us(timings)
    return out


def bench_simulator(config, sim_seconds: float = 40.0, repeats: int = 3) -> dict:
    """The 40 s paper circle in 5 N flown ``repeats`` times after a 1 s flight that pays the
    imports and the compiled kernels' loading (a campaign pays them once per worker).

    ``real_time_factor`` is over all the repeats, as a campaign's figure is over all its
    runs: on a machine whose speed moves from one second to the next the fastest repeat
    (``fastest_real_time_factor``) reads 15-35 % above what the runs sustain."""
    from stwind_companion.simulation import get_scenario, run_scenario

    def fly(seconds: float) -> None:
        run_scenario(config, get_scenario("paper-circle"), "sta-observer", wind_n=5.0, duration_s=seconds)

    fly(1.0)
    walls = []
    c0 = time.process_time()
    for _ in range(repeats):
        t0 = time.perf_counter()
        fly(sim_seconds)
        walls.append(time.perf_counter() - t0)
    # the CPU time too: on shared cores the wall time also counts other processes' turns
    cpu = time.process_time() - c0
    return {
        "sim_seconds": sim_seconds * repeats,
        "wall_seconds": sum(walls),
        "real_time_factor": sim_seconds * repeats / sum(walls),
        "fastest_real_time_factor": sim_seconds / min(walls),
        "cpu_seconds": cpu,
        "sim_s_per_cpu_s": sim_seconds * repeats / cpu,
    }


def main(args) -> int:
    if args.compare_autopilots:
        from stwind_companion import compare

        if args.preset is None:
            args.preset = str(compare.PRESET)
        return compare.main(args)
    config = load_config(args.config)
    log.info("timing update() of %d controllers, %d calls each", len(CONTROLLER_NAMES), args.samples)
    result = {"controllers": bench_controllers(config, args.samples)}
    log.info("timing the in-process simulator")
    result["simulator"] = bench_simulator(config)
    if importlib.util.find_spec("dask") is not None:
        from stwind_companion.campaign.bench import ROUNDS, PlainPythonSimulator, bench_campaign

        log.info("timing the campaign engine on a LocalCluster against the plant in plain Python, %d rounds", ROUNDS)
        with PlainPythonSimulator() as plain_python:
            result["campaign"] = bench_campaign(plain_python)
    log.info("timing the loop latency over loopback (%d setpoints)", args.latency_samples)
    from stwind_companion.app.latency import measure_loop_latency

    result["loop_latency"] = measure_loop_latency(config, samples=args.latency_samples)
    logs = default_logs() if args.logs is None else [Path(p) for p in args.logs]
    if logs:
        from stwind_companion.replay.bench import bench_replay

        log.info("timing replay of %d logs", len(logs))
        result["replay"] = bench_replay(logs, config, mass_kg=3.0 if args.logs is None else None)
    if args.json:
        json.dump(result, sys.stdout, indent=2)
        print()
        return 0
    print(f"{'controller update()':<22}{'median us':>12}{'p99 us':>12}")
    for name, r in result["controllers"].items():
        print(f"{name:<22}{r['median_us']:>12.2f}{r['p99_us']:>12.2f}")
    s = result["simulator"]
    print(
        f"simulator: {s['sim_seconds']:.0f} s simulated in {s['wall_seconds']:.2f} s wall = {s['real_time_factor']:.1f}x real time "
        f"(the fastest circle {s['fastest_real_time_factor']:.1f}x)"
    )
    if "campaign" in result:
        c = result["campaign"]
        for i, r in enumerate(c["rounds"], 1):
            print(
                f"campaign round {i}: {r['runs']} runs on {r['workers']} workers, {r['sim_s_per_wall_s_per_core']:.1f} simulated s "
                f"per wall s per core against {r['single_run_sim_s_per_wall_s']:.1f} for the single run in plain Python = "
                f"{r['ratio']:.2f}x; per CPU second {r['sim_s_per_cpu_s']:.1f} against {r['single_run_sim_s_per_cpu_s']:.1f} = {r['cpu_ratio']:.2f}x"
            )
        print(
            f"campaign engine (median round): {c['ratio']:.2f}x the plain-Python single run per core "
            f"({c['run_sim_s_per_wall_s']:.1f} simulated s per wall s inside the runs; workers prepared in "
            f"{c['worker_prepare_seconds']:.1f} s); Dask overhead {c['dask_overhead_per_run_percent']:.1f} % of a run "
            f"({1e3 * c['dask_overhead_per_run_seconds']:.1f} ms, idle tail included; "
            f"{c['dask_own_overhead_per_run_percent']:.1f} % between and around tasks)"
        )
    for kind, r in result["loop_latency"].items():
        if isinstance(r, dict) and "median_us" in r:
            print(f"loop latency {kind:<11} median {r['median_us']:8.1f} us   p99 {r['p99_us']:8.1f} us")
    for r in result.get("replay", []):
        print(
            f"replay {Path(r['log']).parent.name}/{Path(r['log']).name}: {r['seconds_per_flight_minute']} s per flight minute"
        )
    return 0
