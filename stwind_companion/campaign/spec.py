"""Campaign files: schema, validation and expansion into runs (docs/architecture.md#campaigns).

A campaign file (YAML) names the scenarios, the controllers, the companion's config
(``config``: a file, relative to the campaign file, and ``overrides``), the simulated
vehicle (``vehicle``: a preset of ``config/vehicles/`` or a file, as ``sim --vehicle``,
and ``sitl_overrides``), then the dimensions to vary:

- ``grid``: every combination of its values (a scalar: one value; a list; or
  ``{from: A, to: B, steps: N}``, evenly spaced, ends included);
- ``sample``: ``count`` draws of its ranges (``[lo, hi]`` uniform, ``{integers: [lo,
  hi]}``, ``{choices: [...]}``), ``method: random`` or ``lhs`` (Latin hypercube: each
  dimension cut into ``count`` equal strata, one draw in each, strata shuffled per
  dimension), from ``seed``.

Runs = scenarios x controllers x grid combinations x samples. Everything is checked
before any run: an unknown key, an empty sweep or a bad range is a :class:`CampaignError`
naming the file and the dotted key. The samples are drawn here, in the driver, so the
runs (and their keys) are the same whatever executes them.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from stwind_companion.config import CONTROLLER_NAMES, ConfigError, load_config
from stwind_companion.typedconfig import load_yaml


class CampaignError(ConfigError):
    """A campaign file that cannot run: names the file and the key."""


@dataclass(frozen=True)
class Dimension:
    """A run parameter a campaign may vary, with its bounds (inclusive) and default.

    ``default=None``: the scenario's own value (its wind, noise, duration).
    """

    kind: str  # float | int | bool | choice
    default: Any
    lo: float | None = None
    hi: float | None = None
    choices: tuple = ()
    help: str = ""


DIMENSIONS: dict[str, Dimension] = {
    "wind_n": Dimension("float", None, 0.0, 50.0, help="N, mean wind force (air: the drag force at rest)"),
    "wind_direction_deg": Dimension(
        "float", 90.0, -360.0, 720.0, help="deg clockwise from north the force points to (90: +y, the scenarios')"
    ),
    "wind_model": Dimension("choice", None, choices=("force", "air"), help="force profile or air velocity with drag"),
    "turbulence": Dimension(
        "float", None, 0.0, 10.0, help="Dryden W20 as a multiple of the mean wind speed; 0 off (air)"
    ),
    "ramp_rate_n_s": Dimension(
        "float", None, 1e-3, 1e3, help="N/s the wind force ramps in at (force; null: the scenario's ramp)"
    ),
    "gust_n": Dimension("float", 0.0, 0.0, 50.0, help="N, gust peak on top of the wind (force)"),
    "gust_shape": Dimension("choice", "one-minus-cosine", choices=("one-minus-cosine", "step")),
    "gust_start_s": Dimension("float", 10.0, 0.0, 3600.0, help="s"),
    "gust_duration_s": Dimension("float", 2.0, 1e-3, 600.0, help="s"),
    "mass_error": Dimension("float", 0.0, -0.5, 1.0, help="true mass / configured mass - 1"),
    "hover_throttle_error": Dimension(
        "float", 0.0, -0.5, 0.5, help="assumed / true hover throttle - 1 (thrust delivered x (1 + e))"
    ),
    "noise": Dimension("bool", None, help="EKF-like estimate error on (default the scenario's)"),
    "noise_scale": Dimension("float", 1.0, 0.0, 20.0, help="x every sim.noise error (needs noise)"),
    "latency_s": Dimension(
        "float", 0.0, 0.0, 1.0, help="s added to the estimate's delays (needs noise; noise_scale 0: delay only)"
    ),
    "seed": Dimension("int", None, 0, 2**31 - 1, help="noise and turbulence seed (default sim.seed)"),
    "duration_s": Dimension("float", None, 0.1, 3600.0, help="s, the scenario's duration"),
    "land_on_alarm": Dimension("bool", None, help="descend when the alarm fires (default the scenario's)"),
    "telemetry_drop_rate": Dimension(
        "float",
        0.0,
        0.0,
        0.9,
        help="fraction of the estimates the controller does not get (drawn from seed); the last setpoint is held",
    ),
}

REJECTED: dict[str, str] = {
    "drop_rate": "the dimension is telemetry_drop_rate (the estimates the controller does not get)",
}

TOP_KEYS = (
    "name",
    "description",
    "scenarios",
    "controllers",
    "config",
    "overrides",
    "vehicle",
    "sitl_overrides",
    "grid",
    "sample",
)
SAMPLE_KEYS = ("method", "count", "seed", "dimensions")


@dataclass(frozen=True)
class Campaign:
    """A validated campaign: what to run, and the config every run starts from."""

    name: str
    path: str
    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    overrides: dict  # {"config": companion's, "sitl": simulator's}: the runs' two configs as data
    runs: tuple[dict, ...] = field(repr=False)
    description: str = ""

    def config_id(self) -> str:
        return stable_hash(self.overrides)


def stable_hash(obj: Any) -> str:
    """16 hex digits of SHA-256 over canonical JSON (sorted keys, exact float repr)."""
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_key(params: dict) -> str:
    """A run's identity: its parameters (config fingerprint included); stable across machines."""
    return stable_hash(params)


def _fail(path: str, key: str, msg: str):
    raise CampaignError(f"{path}: {key}: {msg}")


def _check_value(path: str, key: str, name: str, value: Any) -> Any:
    dim = DIMENSIONS[name]
    if dim.kind == "bool":
        if not isinstance(value, bool):
            _fail(path, key, f"expected true or false, got {value!r}")
        return value
    if dim.kind == "choice":
        if value not in dim.choices:
            _fail(path, key, f"must be one of {', '.join(dim.choices)}; got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(path, key, f"expected a number, got {value!r}")
    if dim.kind == "int" and not (isinstance(value, int) or float(value).is_integer()):
        _fail(path, key, f"expected an integer, got {value!r}")
    if not math.isfinite(float(value)) or not dim.lo <= float(value) <= dim.hi:
        _fail(path, key, f"must lie within [{dim.lo:g}, {dim.hi:g}] ({dim.help}), got {value!r}")
    return int(value) if dim.kind == "int" else float(value)


def _dimension_name(path: str, key: str, name: Any) -> str:
    if name in REJECTED:
        _fail(path, key, f"not supported: {REJECTED[name]}")
    if name not in DIMENSIONS:
        _fail(path, key, f"unknown dimension (known: {', '.join(DIMENSIONS)})")
    return name


def _grid_values(path: str, key: str, name: str, spec: Any) -> list:
    if isinstance(spec, dict):
        unknown = set(spec) - {"from", "to", "steps"}
        if unknown or not {"from", "to", "steps"} <= set(spec):
            _fail(
                path,
                key,
                "a range is {from: A, to: B, steps: N}" + (f"; unknown key {min(unknown)}" if unknown else ""),
            )
        lo, hi, steps = spec["from"], spec["to"], spec["steps"]
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            _fail(path, f"{key}.steps", f"must be an integer >= 1, got {steps!r}")
        lo, hi = _check_value(path, f"{key}.from", name, lo), _check_value(path, f"{key}.to", name, hi)
        if DIMENSIONS[name].kind not in ("float", "int") or hi < lo or (steps == 1 and hi != lo):
            _fail(path, key, f"bad range: from {lo!r} to {hi!r} in {steps} steps")
        values = [float(v) for v in np.linspace(lo, hi, steps)]
        return [round(v) for v in values] if DIMENSIONS[name].kind == "int" else values
    values = spec if isinstance(spec, list) else [spec]
    if not values:
        _fail(path, key, "empty sweep: give at least one value")
    return [_check_value(path, f"{key}[{i}]", name, v) for i, v in enumerate(values)]


def _sampler(path: str, key: str, name: str, spec: Any):
    """A function u in [0, 1) -> value for one sampled dimension."""
    dim = DIMENSIONS[name]
    if isinstance(spec, dict) and set(spec) == {"choices"}:
        choices = spec["choices"]
        if not isinstance(choices, list) or not choices:
            _fail(path, f"{key}.choices", "empty sweep: give at least one choice")
        choices = [_check_value(path, f"{key}.choices[{i}]", name, c) for i, c in enumerate(choices)]
        return lambda u: choices[min(int(u * len(choices)), len(choices) - 1)]
    if isinstance(spec, dict) and set(spec) == {"integers"}:
        bounds = spec["integers"]
        if dim.kind != "int":
            _fail(path, key, f"integers ranges are for integer dimensions; {name} is {dim.kind}")
    elif isinstance(spec, list):
        bounds = spec
        if dim.kind not in ("float", "int"):
            _fail(path, key, f"{name} is not numeric: sample it with {{choices: [...]}}")
    else:
        _fail(path, key, "a sampled dimension is [lo, hi], {integers: [lo, hi]} or {choices: [...]}")
    if not isinstance(bounds, list) or len(bounds) != 2:
        _fail(path, key, f"bad range: expected [lo, hi], got {bounds!r}")
    lo, hi = (_check_value(path, f"{key}[{i}]", name, b) for i, b in enumerate(bounds))
    if hi < lo:
        _fail(path, key, f"bad range: lo {lo!r} > hi {hi!r}")
    if dim.kind == "int":
        return lambda u: int(lo + min(int(u * (hi - lo + 1)), hi - lo))
    return lambda u: float(lo + u * (hi - lo))


def _draw(method: str, count: int, ndim: int, seed: int) -> np.ndarray:
    """(count, ndim) points in [0, 1): plain uniform, or a Latin hypercube."""
    rng = np.random.default_rng(seed)
    if method == "random":
        return rng.random((count, ndim))
    u = (np.arange(count)[:, None] + rng.random((count, ndim))) / count
    for j in range(ndim):
        u[:, j] = u[rng.permutation(count), j]
    return u


def _samples(path: str, sample: Any) -> list[dict]:
    if sample is None:
        return [{}]
    if not isinstance(sample, dict):
        _fail(path, "sample", "expected a mapping with method, count, seed, dimensions")
    for key in sample:
        if key not in SAMPLE_KEYS:
            _fail(path, f"sample.{key}", f"unknown key (known here: {', '.join(SAMPLE_KEYS)})")
    method = sample.get("method", "lhs")
    if method not in ("random", "lhs"):
        _fail(path, "sample.method", f"must be random or lhs, got {method!r}")
    count, seed = sample.get("count"), sample.get("seed", 0)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        _fail(path, "sample.count", f"must be an integer >= 1, got {count!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        _fail(path, "sample.seed", f"must be an integer >= 0, got {seed!r}")
    dims = sample.get("dimensions")
    if not isinstance(dims, dict) or not dims:
        _fail(path, "sample.dimensions", "empty sweep: give at least one dimension")
    samplers = {
        _dimension_name(path, f"sample.dimensions.{k}", k): _sampler(path, f"sample.dimensions.{k}", k, v)
        for k, v in dims.items()
    }
    u = _draw(method, count, len(samplers), seed)
    return [{name: f(float(u[i, j])) for j, (name, f) in enumerate(samplers.items())} for i in range(count)]


def _names(path: str, key: str, value: Any, known, what: str) -> tuple[str, ...]:
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, list) or not names:
        _fail(path, key, f"empty sweep: give at least one {what}")
    for i, n in enumerate(names):
        if n not in known:
            _fail(path, f"{key}[{i}]", f"unknown {what} {n!r}; known: {', '.join(known)}")
    return tuple(names)


def deep_merge(base: dict, override: dict) -> dict:
    """``override`` on top of ``base``, section by section (as a --config file overrides the defaults)."""
    out = dict(base)
    for key, value in override.items():
        out[key] = deep_merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _read_mapping(path: str, key: str, file: Path) -> dict:
    try:
        data = yaml.safe_load(file.read_text(encoding="utf-8")) or {}
    except OSError as exc:
        _fail(path, key, f"cannot read {file}: {exc.strerror or exc}")
    except yaml.YAMLError as exc:
        _fail(path, key, f"{file}: not valid YAML: {exc}")
    if not isinstance(data, dict):
        _fail(path, key, f"{file}: top level must be a mapping of config sections")
    return data


def _file(path: Path, value: str) -> Path:
    """A file named in a campaign: relative to the campaign file, else to the working folder."""
    candidate = path.parent / value
    return candidate if candidate.is_file() or not Path(value).is_file() else Path(value)


def _mapping(path: Path, data: dict, key: str) -> dict:
    value = data.get(key) or {}
    if not isinstance(value, dict):
        _fail(str(path), key, "expected a mapping of config sections")
    return value


def _base_overrides(path: Path, data: dict) -> tuple[dict, int]:
    """The two configs every run starts from, as data (so a worker needs no file):
    ``{"config": companion's overrides, "sitl": simulator's overrides}``, each checked by
    its own loader; and the simulator's default seed."""
    from sitl.config import load_sitl_config
    from stwind_companion.simulation.configs import DEFAULT_VEHICLE, vehicle_preset_path

    p = str(path)
    companion: dict = {}
    if data.get("config") is not None:
        if not isinstance(data["config"], str):
            _fail(p, "config", f"expected the path of the companion's config file, got {data['config']!r}")
        companion = _read_mapping(p, "config", _file(path, data["config"]))
    companion = deep_merge(companion, _mapping(path, data, "overrides"))
    vehicle = data.get("vehicle") or DEFAULT_VEHICLE
    if not isinstance(vehicle, str):
        _fail(p, "vehicle", f"expected a preset of config/vehicles/ or a file, got {vehicle!r}")
    try:
        preset = vehicle_preset_path(vehicle if Path(vehicle).suffix == "" else _file(path, vehicle))
    except ConfigError as exc:
        raise CampaignError(f"{p}: vehicle: {exc}") from None
    plant = deep_merge(_read_mapping(p, "vehicle", preset), _mapping(path, data, "sitl_overrides"))
    try:
        load_config(None, overrides=companion)
    except ConfigError as exc:
        raise CampaignError(f"{p}: config/overrides: {exc}") from None
    try:
        seed = load_sitl_config(None, overrides=plant).sim.seed
    except ConfigError as exc:
        raise CampaignError(f"{p}: vehicle/sitl_overrides: {exc}") from None
    return {"config": companion, "sitl": plant}, seed


def load_campaign(path: str | Path, data: dict | None = None) -> Campaign:
    """Read and validate a campaign file (or ``data`` standing for its content) and expand its runs."""
    from stwind_companion.simulation.scenarios import SCENARIOS

    path = Path(path)
    if data is None:
        data = load_yaml(path, "campaign file", CampaignError)
    p = str(path)
    if not isinstance(data, dict):
        raise CampaignError(f"{p}: top level must be a mapping (keys: {', '.join(TOP_KEYS)})")
    for key in data:
        if key not in TOP_KEYS:
            _fail(p, str(key), f"unknown key (known here: {', '.join(TOP_KEYS)})")
    for key in ("scenarios", "controllers"):
        if key not in data:
            _fail(p, key, "missing")
    scenarios = _names(p, "scenarios", data["scenarios"], list(SCENARIOS), "scenario")
    controllers = _names(p, "controllers", data["controllers"], CONTROLLER_NAMES, "controller")
    overrides, default_seed = _base_overrides(path, data)
    grid = data.get("grid") or {}
    if not isinstance(grid, dict):
        _fail(p, "grid", "expected a mapping of dimension: values")
    axes = {_dimension_name(p, f"grid.{k}", k): _grid_values(p, f"grid.{k}", k, v) for k, v in grid.items()}
    samples = _samples(p, data.get("sample"))
    both = set(axes) & set(samples[0])
    if both:
        _fail(p, f"sample.dimensions.{min(both)}", "also in grid: vary a dimension in one place")
    config_id = stable_hash(overrides)
    runs = []
    for scenario, controller in itertools.product(scenarios, controllers):
        for combo in itertools.product(*axes.values()):
            for drawn in samples:
                params = resolve(SCENARIOS[scenario], {**dict(zip(axes, combo)), **drawn}, p, default_seed)
                params.update(scenario=scenario, controller=controller, config_id=config_id)
                runs.append({"key": run_key(params), **params})
    return Campaign(
        name=str(data.get("name") or path.stem),
        path=p,
        scenarios=scenarios,
        controllers=controllers,
        overrides=overrides,
        runs=tuple(runs),
        description=str(data.get("description") or ""),
    )


def resolve(scenario, given: dict, path: str, default_seed: int) -> dict:
    """Every dimension's value for one run: the given ones, else the defaults and the
    scenario's own (so a row says exactly what flew, and its key does not depend on
    how it was written)."""
    base = scenario.make_wind(scenario.default_wind_n)
    out = {}
    for name, dim in DIMENSIONS.items():
        out[name] = given.get(name, dim.default)
    if out["wind_n"] is None:
        out["wind_n"] = float(scenario.default_wind_n)
    if out["wind_model"] is None:
        out["wind_model"] = "air" if base.kind == "air" else "force"
    if out["turbulence"] is None:
        out["turbulence"] = 1.0 if base.turbulence else 0.0
    if out["noise"] is None:
        out["noise"] = bool(scenario.noise_default)
    if out["seed"] is None:
        out["seed"] = int(default_seed)
    if out["duration_s"] is None:
        out["duration_s"] = float(scenario.duration_s)
    if out["land_on_alarm"] is None:
        out["land_on_alarm"] = bool(scenario.land_on_alarm)
    if out["wind_model"] == "air":
        if out["gust_n"] or out["ramp_rate_n_s"] is not None:
            key = "gust_n" if out["gust_n"] else "ramp_rate_n_s"
            _fail(path, key, f"a force profile: scenario {scenario.name} with wind_model air cannot take it")
    elif out["turbulence"]:
        _fail(path, "turbulence", "Dryden turbulence is an air velocity: it needs wind_model air")
    if not out["noise"] and (out["noise_scale"] != 1.0 or out["latency_s"] != 0.0):
        key = "latency_s" if out["latency_s"] else "noise_scale"
        _fail(
            path,
            key,
            f"needs noise on (scenario {scenario.name} has it off): set noise: true, and noise_scale: 0 for a delay alone",
        )
    return out
