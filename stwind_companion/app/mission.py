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
Positions are relative to where the mission starts: where the take-off ended, at
``altitude_m`` above the take-off ground (auto engage), or the vehicle itself (on_guided). The yaw is held at its
value when the companion engages (docs/method.md#tilt-limit).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stwind_companion import trajectory
from stwind_companion.config import ConfigError
from stwind_companion.control.types import Vec3
from stwind_companion.typedconfig import load_yaml

BUILTIN = ("hover", "line", "circle", "figure8")


class MissionError(ConfigError):
    """A mission name or file that cannot be flown; the message says why."""


@dataclass(frozen=True)
class Mission:
    """A named mission: its type, parameters and the altitude it is flown at."""

    name: str
    kind: str
    altitude_m: float
    params: dict

    def trajectory(self, origin_ned: Vec3, yaw: float) -> trajectory.Trajectory:
        """The reference trajectory started at ``origin_ned`` with the yaw held at ``yaw``."""
        p = self.params
        if self.kind == "hover":
            return trajectory.Hover(duration_s=p["duration_s"], yaw=yaw, origin_ned=origin_ned)
        if self.kind == "circle":
            return trajectory.Circle(p["radius_m"], p["period_s"], p["duration_s"], p["direction"], yaw, origin_ned)
        if self.kind == "figure8":
            return trajectory.Figure8(p["size_m"], p["period_s"], p["duration_s"], yaw, origin_ned)
        if self.kind == "line":
            points = ((0.0, 0.0, 0.0), tuple(p["offset_ned_m"]))
            return trajectory.Waypoints(points, p["speed_m_s"], p["hold_s"], yaw, origin_ned)
        if self.kind == "waypoints":
            return trajectory.Waypoints(tuple(p["points_ned"]), p["speed_m_s"], p["hold_s"], yaw, origin_ned)
        raise MissionError(f"mission {self.name}: unknown type {self.kind!r}")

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
        raise MissionError(
            f"{where}: a mission file is a mapping with a 'type' ({', '.join(BUILTIN + ('waypoints',))})"
        )
    kind = data.pop("type")
    altitude = _number(where, "altitude_m", data.pop("altitude_m", config.mission.altitude_m))
    if kind == "waypoints":
        allowed = {"points_ned", "speed_m_s", "hold_s"}
        params = {"speed_m_s": 0.5, "hold_s": 5.0}
    elif kind in BUILTIN:
        params = _section(config, kind)
        allowed = set(params)
    else:
        raise MissionError(f"{where}: unknown mission type {kind!r}; known: {', '.join(BUILTIN + ('waypoints',))}")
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
    if kind == "waypoints" and "points_ned" not in params:
        raise MissionError(f"{where}: a waypoints mission needs points_ned")
    if kind == "circle" and not -1.0 <= params["direction"] <= 1.0:
        raise MissionError(f"{where}: direction must be 1 or -1")
    mission = Mission(path.stem, kind, altitude, params)
    mission.trajectory((0.0, 0.0, 0.0), 0.0)  # the trajectory's own checks, now rather than in flight
    return mission


def load_mission(config, name_or_file: str | None = None) -> Mission:
    """The mission named (built-in) or the file given; default: ``config.mission.name``."""
    name = name_or_file or config.mission.name
    if name in BUILTIN:
        return Mission(name, name, config.mission.altitude_m, _section(config, name))
    path = Path(name)
    if path.suffix in (".yaml", ".yml") or path.exists():
        try:
            return _from_file(config, path)
        except ValueError as exc:
            if isinstance(exc, MissionError):
                raise
            raise MissionError(f"{path}: {exc}") from None
    raise MissionError(f"unknown mission {name!r}: use one of {', '.join(BUILTIN)} or a mission YAML file")
