"""The whole configuration and its loading: layers merged, old keys refused, derived values resolved.

``load_config`` reads ``config/default.yaml`` (the source tree's, else the installed
copy), the user's files and overrides on top, then resolves what the file leaves to be
derived: the vehicle's max thrust and the thrust limits in N, checked against each other.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from stwind_companion.config.alarm import AlarmConfig
from stwind_companion.config.controller import ControllerConfig
from stwind_companion.config.flight import MissionConfig, SupervisorConfig
from stwind_companion.config.link import LinkConfig, MavlinkConfig
from stwind_companion.config.service import LoggingConfig, ReplayConfig, ServiceConfig
from stwind_companion.config.vehicle import THRUST_TO_WEIGHT_RANGE, LimitsConfig, ThrustScaleConfig, VehicleConfig
from stwind_companion.typedconfig import ConfigError, Origins, as_paths, load_layers, read_yaml, schema


@schema
class Config:
    vehicle: VehicleConfig
    controller: ControllerConfig
    limits: LimitsConfig
    thrust_scale: ThrustScaleConfig
    alarm: AlarmConfig
    mavlink: MavlinkConfig
    link: LinkConfig
    supervisor: SupervisorConfig
    mission: MissionConfig
    logging: LoggingConfig
    service: ServiceConfig
    replay: ReplayConfig
    source_files: tuple[str, ...] = ()


_REPO_CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"
_INSTALLED_CONFIG_DIR = Path(sys.prefix) / "share" / "stwind-companion" / "config"


def config_dir() -> Path:
    """Folder holding ``default.yaml`` (the source tree's, else the installed copy)."""
    for candidate in (_REPO_CONFIG_DIR, _INSTALLED_CONFIG_DIR):
        if (candidate / "default.yaml").is_file():
            return candidate
    raise ConfigError(f"default.yaml not found in {_REPO_CONFIG_DIR} or {_INSTALLED_CONFIG_DIR}")


def default_config_path() -> Path:
    return config_dir() / "default.yaml"


_SIMULATOR_VEHICLE_KEYS = {
    ("vehicle", "arm_length_m"),
    ("vehicle", "inertia_kg_m2"),
    ("vehicle", "thrust_coefficient_n_s2"),
    ("vehicle", "torque_coefficient_n_m_s2"),
    ("vehicle", "max_rotor_speed_rad_s"),
    ("vehicle", "min_rotor_speed_rad_s"),
    ("vehicle", "motor_time_constant_s"),
    ("vehicle", "rotor_inertia_kg_m2"),
    ("vehicle", "frame"),
}
"""Keys an older companion config had in ``vehicle``: now the simulator's (``sitl/defaults.yaml``)."""


def _refuse_simulator_keys(data: dict[str, Any], origins: Origins) -> None:
    """An old config still holding the simulator's settings: say where they went."""
    for section in ("sim", "autopilot"):
        if section in data:
            raise origins.error(
                section,
                "the simulator's settings are no longer in the companion's config: move "
                "this section to a file for stwind-sitl --config / sim|demo --sitl-config "
                "(sitl/defaults.yaml has every key)",
            )
    for section, key in sorted(_SIMULATOR_VEHICLE_KEYS):
        if key in (data.get(section) or {}):
            raise origins.error(
                f"{section}.{key}",
                "the airframe's rotor constants, inertia and motor lag are the "
                "simulator's (its vehicle section, sitl/defaults.yaml); the companion needs only "
                "vehicle.mass_kg and, if known, vehicle.max_thrust_n or vehicle.thrust_to_weight",
            )


def _resolve(cfg: Config, origins: Origins) -> Config:
    """Derive the vehicle's max thrust and the thrust limits in N; check they fit together."""
    v, lim, a = cfg.vehicle, cfg.limits, cfg.alarm
    if not v.mass_kg > 0.0:
        raise origins.error(
            "vehicle.mass_kg",
            f"must be > 0, got {v.mass_kg:g}: write the take-off mass in kg "
            "(weighed with battery and payload), e.g. vehicle: {mass_kg: 1.8}",
        )
    lo, hi = THRUST_TO_WEIGHT_RANGE
    if v.max_thrust_n is not None:
        twr, key = v.max_thrust_n / v.weight_n, "vehicle.max_thrust_n"
        what = f"{v.max_thrust_n:g} N is {twr:.2f} x the weight {v.weight_n:.1f} N"
    else:
        twr, key, what = v.thrust_to_weight, "vehicle.thrust_to_weight", f"{v.thrust_to_weight:g}"
    if not lo <= twr <= hi:
        raise origins.error(
            key,
            f"thrust-to-weight {what} is outside [{lo:g}, {hi:g}]: write vehicle.max_thrust_n "
            "(N, all motors at full throttle, from the motor/prop data) or vehicle.thrust_to_weight "
            f"between {lo:g} and {hi:g} (1 / MOT_THST_HOVER is a good estimate)",
        )
    max_thrust_n = twr * v.weight_n
    vehicle = dataclasses.replace(v, thrust_to_weight=twr, max_thrust_n=max_thrust_n)
    t_min = lim.thrust_min_n if lim.thrust_min_n is not None else lim.thrust_min_fraction_of_weight * v.weight_n
    t_max = lim.thrust_max_n if lim.thrust_max_n is not None else lim.thrust_max_fraction_of_max_thrust * max_thrust_n
    if t_max > max_thrust_n:
        raise origins.error(
            "limits.thrust_max_n",
            f"{t_max:g} N exceeds the vehicle's max thrust {max_thrust_n:.1f} N "
            "(vehicle.max_thrust_n / thrust_to_weight): remove it to use "
            "limits.thrust_max_fraction_of_max_thrust, or give the vehicle's max thrust",
        )
    if t_min >= t_max:
        key = "limits.thrust_min_n" if lim.thrust_min_n is not None else "limits.thrust_min_fraction_of_weight"
        raise origins.error(key, f"the minimum thrust {t_min:.2f} N must be below the maximum {t_max:.2f} N")
    if t_max * math.cos(lim.angle_max_rad) <= v.weight_n:
        raise origins.error(
            "limits.angle_max_deg",
            f"at {lim.angle_max_deg:g} deg the thrust limit {t_max:.1f} N "
            f"cannot hold the weight {v.weight_n:.1f} N: lower it or raise the thrust limit",
        )
    if (a.warn_force_n is None) != (a.alarm_force_n is None):
        given = "alarm.warn_force_n" if a.warn_force_n is not None else "alarm.alarm_force_n"
        raise origins.error(
            given,
            "give both alarm.warn_force_n and alarm.alarm_force_n (N), or neither to use "
            "alarm.warn_fraction / alarm.alarm_fraction of LAND's capacity",
        )
    if a.relative and a.warn_fraction > a.alarm_fraction:
        raise origins.error("alarm.warn_fraction", "the warning level must not exceed alarm.alarm_fraction")
    if a.warn_force_n is not None and a.alarm_force_n is not None and a.warn_force_n > a.alarm_force_n:
        raise origins.error("alarm.warn_force_n", "the warning level must not exceed alarm.alarm_force_n")
    for axis in ("x", "y", "z"):
        g = getattr(cfg.controller.adaptive_sta, axis)
        if not g.alpha_min <= g.alpha_initial <= g.alpha_max:
            raise origins.error(
                f"controller.adaptive_sta.{axis}.alpha_initial", "must lie within [alpha_min, alpha_max]"
            )
    limits = dataclasses.replace(lim, thrust_min_n=t_min, thrust_max_n=t_max)
    return dataclasses.replace(cfg, vehicle=vehicle, limits=limits)


def load_config(
    path: str | Path | Sequence[str | Path] | None = None, overrides: dict[str, Any] | None = None
) -> Config:
    """Load ``default.yaml``, then the user file(s) ``path`` and a dict of overrides on top.

    Raises :class:`ConfigError` naming the file and the dotted key on any problem.
    """
    default_path = default_config_path()
    layers = [(str(p), read_yaml(p)) for p in as_paths(path)]
    if overrides:
        layers.append(("<overrides>", overrides))
    for source, data in layers:
        _refuse_simulator_keys(data, Origins(source))
    cfg, origins = load_layers(Config, default_path, path, overrides)
    return _resolve(cfg, origins)
