"""One campaign run on the in-process simulator, and a batch of them (what a Dask task runs).

The only module of the campaign that touches the simulator: it builds the run's two
configs (the companion's and the simulator's, from the campaign's overrides through their
own loaders), the plant's changes (mass error, noise level, latency: what the vehicle
truly is, unknown to the controller), the
scenario with the run's wind, and calls :func:`~stwind_companion.simulation.run_scenario`,
the function ``sim`` calls. A run that raises becomes a row with its error text.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import logging
import math
import time
import traceback

import numpy as np

from stwind_companion.config import load_config, replace_in
from stwind_companion.control import jit as control_jit
from stwind_companion.simulation import RunMetrics, compute_metrics, get_scenario, run_scenario

log = logging.getLogger(__name__)

LOST_ERROR_M = 1.0
"""Loss of control: over the last LOST_WINDOW_S of tracking the position is on average
1 m or more from its reference (not recovering: every controller that holds flies the
scenarios to centimetres, the slowest, pid, to tens of centimetres after a wind step),
or it was ever LOST_MAX_ERROR_M off, or the vehicle touched the ground without a landing."""
LOST_WINDOW_S = 1.0
LOST_MAX_ERROR_M = 3.0
MISSED_SLACK_S = 1.0
"""A missed alarm: no alarm although the true force stayed above the alarm level for
longer than the alarm's hold time plus this (the observer's settling)."""
SATURATION_MARGIN = 0.01
"""A command within 1 % of a limit (tilt, thrust min or max) counts as saturated."""

METRIC_FIELDS = tuple(f.name for f in dataclasses.fields(RunMetrics))
EXTRA_FIELDS = (
    "outcome",
    "lost",
    "false_alarm",
    "missed_alarm",
    "alarm_level_n",
    "peak_force_true_n",
    "thrust_chatter",
    "saturation_fraction",
    "sim_s",
    "wall_s",
    "error",
)
OUTCOMES = ("tracking", "alarm", "alarm-landed", "lost", "error")
"""tracking: no alarm, control kept; alarm: the alarm fired, control kept (the scenario
does not land); alarm-landed: the alarm fired and the vehicle landed; lost; error: the run raised."""

_NOISE_TIMES = ("position_wander_time_s",)


@functools.lru_cache(maxsize=8)
def _base_configs(overrides_json: str):
    """The runs' two configs, loaded once per worker process for each campaign."""
    from sitl.config import load_sitl_config

    overrides = json.loads(overrides_json)
    return load_config(None, overrides=overrides["config"]), load_sitl_config(None, overrides=overrides["sitl"])


def run_configs(overrides: dict, params: dict):
    """(the companion's config, the plant's) of one run: the plant is the vehicle as it
    truly is, its mass, estimate errors and delays unknown to the controller."""
    config, plant = _base_configs(json.dumps(overrides, sort_keys=True))
    if params["mass_error"]:
        plant = replace_in(plant, "vehicle.mass_kg", plant.vehicle.mass_kg * (1.0 + params["mass_error"]))
    noise = plant.sim.noise
    if params["noise_scale"] != 1.0:
        changes = {}
        for f in dataclasses.fields(noise):
            value = getattr(noise, f.name)
            if f.name.endswith("_delay_s") or f.name in _NOISE_TIMES:
                continue
            changes[f.name] = (
                tuple(v * params["noise_scale"] for v in value)
                if isinstance(value, tuple)
                else value * params["noise_scale"]
            )
        noise = dataclasses.replace(noise, **changes)
    if params["latency_s"]:
        lat = params["latency_s"]
        noise = dataclasses.replace(
            noise,
            position_delay_s=noise.position_delay_s + lat,
            velocity_delay_s=noise.velocity_delay_s + lat,
            attitude_delay_s=noise.attitude_delay_s + lat,
        )
    if noise is not plant.sim.noise:
        plant = replace_in(plant, "sim.noise", noise)
    return config, plant


def run_scenario_for(params: dict):
    """The named scenario with this run's wind and landing behaviour."""
    scenario = get_scenario(params["scenario"])
    base = scenario.make_wind(params["wind_n"])
    kind = "air" if params["wind_model"] == "air" else "force_ramp"
    spec = dataclasses.replace(
        # 90 deg is the scenarios' own direction: None keeps its exact unit vector (cos 90 deg
        # is 6e-17, not 0), so such a run is bit for bit the one `sim` flies
        base,
        kind=kind,
        direction_deg=None if params["wind_direction_deg"] == 90.0 else params["wind_direction_deg"],
        turbulence=kind == "air" and params["turbulence"] > 0.0,
        turbulence_scale=params["turbulence"] or 1.0,
        gust_n=params["gust_n"],
        gust_shape=params["gust_shape"],
        gust_start_s=params["gust_start_s"],
        gust_duration_s=params["gust_duration_s"],
    )
    if kind == "force_ramp" and params["ramp_rate_n_s"] is not None:
        spec = dataclasses.replace(spec, ramp_s=params["wind_n"] / params["ramp_rate_n_s"])
    return dataclasses.replace(scenario, make_wind=lambda w: spec, land_on_alarm=params["land_on_alarm"])


def fly(params: dict, overrides: dict):
    """Fly one run: (RunLog, controller config)."""
    config, plant = run_configs(overrides, params)
    run = run_scenario(
        config,
        run_scenario_for(params),
        params["controller"],
        wind_n=params["wind_n"],
        noise=params["noise"],
        seed=params["seed"],
        duration_s=params["duration_s"],
        plant_config=plant,
        throttle_scale=1.0 + params["hover_throttle_error"],
        telemetry_drop_rate=params["telemetry_drop_rate"],
    )
    return run, config


def _outcome(run, metrics: RunMetrics, config) -> dict:
    track = ~run.landing
    err = np.linalg.norm(run.position_ned - run.reference_ned, axis=1)
    grounded = run.position_ned[track, 2] >= -0.01
    finite = bool(np.all(np.isfinite(run.position_ned)))
    tail = track & (run.time_s >= run.time_s[track][-1] - LOST_WINDOW_S) if track.any() else track
    lost = (
        (not finite)
        or bool(np.any(grounded))
        or bool(np.any(err[track] >= LOST_MAX_ERROR_M))
        or (bool(tail.any()) and float(np.mean(err[tail])) >= LOST_ERROR_M)
    )
    if lost:
        outcome = "lost"
    elif metrics.alarm_time_s is not None:
        outcome = "alarm-landed" if metrics.landed else "alarm"
    else:
        outcome = "tracking"
    level = float(run.alarm_levels_n[1])
    force = np.hypot(run.force_true_n[:, 0], run.force_true_n[:, 1])
    period = float(np.median(np.diff(run.time_s))) if run.time_s.size > 1 else 0.0
    time_above = float(np.count_nonzero(force > level)) * period
    thrust = run.thrust_n
    limits = config.limits
    tilt = run.tilt_rad
    sat = (
        (tilt >= limits.angle_max_rad * (1.0 - SATURATION_MARGIN))
        | (thrust >= limits.thrust_max_n * (1.0 - SATURATION_MARGIN))
        | (thrust <= limits.thrust_min_n * (1.0 + SATURATION_MARGIN))
    )
    chatter = float(np.sqrt(np.mean(np.diff(thrust) ** 2))) / config.vehicle.weight_n if thrust.size > 1 else 0.0
    return {
        "outcome": outcome,
        "lost": lost,
        "false_alarm": metrics.alarm_time_s is not None and metrics.detection_delay_s is None,
        "missed_alarm": metrics.alarm_time_s is None and time_above > config.alarm.alarm_hold_s + MISSED_SLACK_S,
        "alarm_level_n": level,
        "peak_force_true_n": float(force.max()) if force.size else 0.0,
        "thrust_chatter": chatter,
        "saturation_fraction": float(np.mean(sat)),
        "sim_s": float(run.time_s[-1]),
    }


def run_one(params: dict, overrides: dict) -> dict:
    """One row: the run's parameters, every metric ``sim`` reports, outcome, wall time, error."""
    t0 = time.perf_counter()
    row = dict(params)
    try:
        run, config = fly(params, overrides)
        metrics = compute_metrics(run, run.alarm_levels_n[1], has_observer=params["controller"].endswith("observer"))
        row.update(metrics.to_dict())
        row.update(_outcome(run, metrics, config))
        row["error"] = None
    except Exception as exc:  # a run that raises is a result, not the campaign's end
        log.warning("run %s raised: %s", params.get("key"), exc)
        row.update({k: None for k in METRIC_FIELDS})
        row.update({k: None for k in EXTRA_FIELDS})
        row["outcome"] = "error"
        row["error"] = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=4)}"
    for k, v in list(row.items()):
        if isinstance(v, float) and not math.isfinite(v):
            row[k] = None
    row["wall_s"] = time.perf_counter() - t0
    return row


def prepare_worker() -> dict:
    """Import the simulator and load (or compile) the kernels: a short run, not recorded;
    which kernels this process compiled (the controller core's where ``STWIND_COMPILE=1``)."""
    from sitl.plant import jit as plant_jit  # here: importing it imports numba, which the companion never does

    run_scenario(load_config(None), get_scenario("hover"), "pid", duration_s=0.1)
    return {"plant_compiled": plant_jit.COMPILED, "controller_compiled": control_jit.COMPILED}


def run_batch(runs: list[dict], overrides: dict) -> list[dict]:
    """Runs one after the other in this process: the unit of work of one Dask task.

    A campaign's mass error is on purpose: the simulator's warning that the companion's
    mass differs from the plant's is kept out of the log for its runs.
    """
    pairing = logging.getLogger("stwind_companion.simulation.configs")
    level = pairing.level
    pairing.setLevel(logging.ERROR)
    try:
        return [run_one(params, overrides) for params in runs]
    finally:
        pairing.setLevel(level)
