"""Missions: what the companion flies once engaged, on the shared trajectories.

A mission is built from :mod:`stwind_companion.trajectory` (the same code as the
simulator's scenarios), either by name with the parameters of the config's ``mission``
section (``hover``, ``line``, ``circle``, ``figure8``), or from a YAML file:

.. code-block:: yaml

    type: waypoints            # hover | line | circle | figure8 | waypoints
    altitude_m: 3.0            # optional, else mission.altitude_m
    points_ned: [[0, 0, 0], [4, 0, 0], [4, 4, -1], [0, 0, 0]]
    speed_m_s: 0.8
    hold_s: 5.0

Other types take the keys of their config section (any subset; the rest from config).
Each type is one function registered in :data:`MISSION_TYPES` with :func:`mission_type`
(docs/architecture.md#extension-points).
Positions are relative to where the mission starts: where the take-off ended, at
``altitude_m`` above the take-off ground (auto engage), or the vehicle itself (on_guided). The yaw is held at its
value when the companion engages (docs/method.md#tilt-limit).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stwind_companion import trajectory
from stwind_companion.config import ConfigError
from stwind_companion.control.types import Vec3
from stwind_companion.registry import Registry
from stwind_companion.typedconfig import load_yaml


class MissionError(ConfigError):
    """A mission name or file that cannot be flown; the message says why."""


Build = Callable[[Mapping[str, Any], Vec3, float], trajectory.Trajectory]
"""(params, origin_ned (m), yaw (rad)) -> the reference trajectory."""


@dataclass(frozen=True)
class MissionType:
    """How one type of mission becomes a trajectory, and where its parameters come from.

    A type ``by_name`` takes its parameters from the config section ``mission.<name>``
    and is flown by its name alone; the others only from a file, with ``defaults`` for the
    keys it may leave out and ``required`` the ones it must give.
    """

    build: Build
    by_name: bool = True
    defaults: Mapping[str, float] = field(default_factory=dict)
    required: tuple[str, ...] = ()


MISSION_TYPES: Registry[MissionType] = Registry("mission type", MissionError)
"""The mission types, by the name a file's ``type`` (or ``--mission``) gives."""


def mission_type(name: str, **options: Any) -> Callable[[Build], Build]:
    """Decorator: register ``build`` as the mission type ``name`` (options: :class:`MissionType`'s)."""

    def register(build: Build) -> Build:
        MISSION_TYPES.register(name, MissionType(build, **options))
        return build

    return register


@mission_type("hover")
def _hover(p: Mapping[str, Any], origin_ned: Vec3, yaw: float) -> trajectory.Trajectory:
    return trajectory.Hover(duration_s=p["duration_s"], yaw=yaw, origin_ned=origin_ned)


@mission_type("line")
def _line(p: Mapping[str, Any], origin_ned: Vec3, yaw: float) -> trajectory.Trajectory:
    points = ((0.0, 0.0, 0.0), tuple(p["offset_ned_m"]))
    return trajectory.Waypoints(points, p["speed_m_s"], p["hold_s"], yaw, origin_ned)


@mission_type("circle")
def _circle(p: Mapping[str, Any], origin_ned: Vec3, yaw: float) -> trajectory.Trajectory:
    return trajectory.Circle(p["radius_m"], p["period_s"], p["duration_s"], p["direction"], yaw, origin_ned)


@mission_type("figure8")
def _figure8(p: Mapping[str, Any], origin_ned: Vec3, yaw: float) -> trajectory.Trajectory:
    return trajectory.Figure8(p["size_m"], p["period_s"], p["duration_s"], yaw, origin_ned)


@mission_type("waypoints", by_name=False, defaults={"speed_m_s": 0.5, "hold_s": 5.0}, required=("points_ned",))
def _waypoints(p: Mapping[str, Any], origin_ned: Vec3, yaw: float) -> trajectory.Trajectory:
    return trajectory.Waypoints(tuple(p["points_ned"]), p["speed_m_s"], p["hold_s"], yaw, origin_ned)


def _by_name() -> tuple[str, ...]:
    return tuple(n for n in MISSION_TYPES.names() if MISSION_TYPES.get(n).by_name)


@dataclass(frozen=True)
class Mission:
    """A named mission: its type, parameters and the altitude it is flown at."""

    name: str
    kind: str
    altitude_m: float
    params: dict

    def trajectory(self, origin_ned: Vec3, yaw: float) -> trajectory.Trajectory:
        """The reference trajectory started at ``origin_ned`` with the yaw held at ``yaw``."""
        try:
            build = MISSION_TYPES.get(self.kind).build
        except MissionError:
            raise MissionError(f"mission {self.name}: unknown type {self.kind!r}") from None
        return build(self.params, origin_ned, yaw)

    @property
    def duration_s(self) -> float:
        return self.trajectory((0.0, 0.0, 0.0), 0.0).duration_s


def _section(config, kind: str) -> dict:
    return dataclasses.asdict(getattr(config.mission, kind))


def _number(where: str, key: str, value: Any, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MissionError(f"{where}: {key} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise MissionError(f"{where}: {key} must be > 0, got {value!r}")
    return float(value)


def _point(where: str, key: str, value: Any) -> Vec3:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise MissionError(f"{where}: {key} must be a list of 3 numbers [north, east, down] in m, got {value!r}")
    return tuple(_number(where, key, v, positive=False) for v in value)  # type: ignore[return-value]


def _from_file(config, path: Path) -> Mission:
    where = str(path)
    data = load_yaml(path, "mission file", MissionError)
    if not isinstance(data, dict) or "type" not in data:
        raise MissionError(f"{where}: a mission file is a mapping with a 'type' ({', '.join(MISSION_TYPES)})")
    kind = data.pop("type")
    altitude = _number(where, "altitude_m", data.pop("altitude_m", config.mission.altitude_m))
    try:
        spec = MISSION_TYPES.get(kind)
    except MissionError as exc:
        raise MissionError(f"{where}: {exc}") from None
    params: dict[str, Any] = _section(config, kind) if spec.by_name else dict(spec.defaults)
    allowed = set(params) | set(spec.required)
    for key, value in data.items():
        if key not in allowed:
            raise MissionError(
                f"{where}: unknown key {key!r} for a {kind} mission (known: {', '.join(sorted(allowed))})"
            )
        if key == "points_ned":
            if not isinstance(value, list) or not value:
                raise MissionError(f"{where}: points_ned must be a non-empty list of [north, east, down] points")
            params[key] = tuple(_point(where, f"points_ned[{i}]", v) for i, v in enumerate(value))
        elif key == "offset_ned_m":
            params[key] = _point(where, key, value)
        else:
            params[key] = _number(where, key, value, positive=key not in ("hold_s", "direction"))
    for key in spec.required:
        if key not in params:
            raise MissionError(f"{where}: a {kind} mission needs {key}")
    if kind == "circle" and not -1.0 <= params["direction"] <= 1.0:
        raise MissionError(f"{where}: direction must be 1 or -1")
    mission = Mission(path.stem, kind, altitude, params)
    mission.trajectory((0.0, 0.0, 0.0), 0.0)  # the trajectory's own checks, now rather than in flight
    return mission


def load_mission(config, name_or_file: str | None = None) -> Mission:
    """The mission named (built-in) or the file given; default: ``config.mission.name``."""
    name = name_or_file or config.mission.name
    if name in _by_name():
        return Mission(name, name, config.mission.altitude_m, _section(config, name))
    path = Path(name)
    if path.suffix in (".yaml", ".yml") or path.exists():
        try:
            return _from_file(config, path)
        except ValueError as exc:
            if isinstance(exc, MissionError):
                raise
            raise MissionError(f"{path}: {exc}") from None
    raise MissionError(f"unknown mission {name!r}: use one of {', '.join(_by_name())} or a mission YAML file")
