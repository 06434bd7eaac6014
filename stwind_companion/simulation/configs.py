"""The two configs a simulation composes: the companion's and the simulator's.

The companion's config (``config/default.yaml`` + ``--config``) is what would fly on the
drone; the simulator's (``sitl/defaults.yaml`` + a vehicle preset of ``config/vehicles/``
+ ``--sitl-config``) is the vehicle as it truly is and the fake autopilot flying it
(docs/architecture.md#configuration). ``sim`` and ``demo`` load both; each file is
validated against its own schema, so a plant key in the companion's file is an error
naming the file.
"""

from __future__ import annotations

import functools
import logging
from pathlib import Path

from stwind_companion.config import ConfigError, config_dir

log = logging.getLogger(__name__)

DEFAULT_VEHICLE = "paper-quad"
"""The simulator's default vehicle preset: the paper's quadrotor (Table I), ANGLE_MAX 45 deg."""
MASS_MISMATCH = 0.1
"""Relative difference of the companion's mass from the plant's that is warned about."""


def vehicle_preset_path(vehicle: str | Path) -> Path:
    """A preset name of ``config/vehicles/`` (``paper-quad``, ``sitl-plus-3kg``) or a file."""
    preset = config_dir() / "vehicles" / f"{vehicle}.yaml"
    if preset.is_file():
        return preset
    if Path(vehicle).is_file():
        return Path(vehicle)
    known = ", ".join(sorted(p.stem for p in (config_dir() / "vehicles").glob("*.yaml")))
    raise ConfigError(f"vehicle {vehicle!r}: neither a preset of {config_dir() / 'vehicles'} ({known}) nor a file")


def load_plant(vehicle: str | Path = DEFAULT_VEHICLE, path: str | Path | None = None, overrides: dict | None = None):
    """The simulator's config: its defaults, the vehicle preset, then ``path`` and ``overrides``."""
    from sitl.config import load_sitl_config

    layers = [vehicle_preset_path(vehicle)] + ([Path(path)] if path is not None else [])
    return load_sitl_config(layers, overrides)


@functools.lru_cache(maxsize=1)
def default_plant():
    """The simulator's default vehicle (loaded once): what ``sim`` flies without options."""
    return load_plant()


def check_pair(config, plant) -> None:
    """The companion's and the simulator's configs fit together (raises :class:`ConfigError`)."""
    if plant.sim.physics_rate_hz < config.controller.rate_hz:
        raise ConfigError(
            f"sim.physics_rate_hz {plant.sim.physics_rate_hz:g} Hz ({plant.source_files[-1]}) must be "
            f"at least controller.rate_hz {config.controller.rate_hz:g} Hz ({config.source_files[-1]})"
        )
    if abs(config.vehicle.mass_kg / plant.vehicle.mass_kg - 1.0) > MASS_MISMATCH:
        log.warning(
            "the companion's vehicle.mass_kg %g kg differs from the simulated vehicle's %g kg (%s): "
            "write vehicle: {mass_kg: %g} in the companion's --config",
            config.vehicle.mass_kg,
            plant.vehicle.mass_kg,
            plant.source_files[-1],
            plant.vehicle.mass_kg,
        )
