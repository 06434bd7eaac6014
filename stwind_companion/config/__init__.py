"""The companion's configuration: typed, validated, loaded once (the drone's config file).

The single source of default values is ``config/default.yaml``; the dataclasses of this
package carry no defaults, so a key missing there is an error rather than a silent fallback.
A user file overrides any subset of keys on top of the defaults; the generic loader
(:mod:`stwind_companion.typedconfig`, shared with the simulator's own config in
``sitl.config``) names the offending key and file in every :class:`ConfigError`.

The vehicle is described by what its owner knows (docs/method.md#vehicle-profile): the
mass, optionally its max thrust or thrust-to-weight. What the autopilot knows (hover
throttle, thrust curve, ANGLE_MAX) is read from it on connect; the thrust limits are
fractions of the weight and of the max thrust, the wind-alarm levels fractions of LAND's
capacity m g tan(ANGLE_MAX), both resolved to newtons here or on connect.

Modules, one per seam: :mod:`.vehicle` (profile, command limits), :mod:`.controller`
(the laws' gains), :mod:`.alarm`, :mod:`.link` (MAVLink), :mod:`.flight` (supervisor,
missions), :mod:`.service` (logs, the systemd service, replay) and :mod:`.loader` (the
root :class:`Config` and :func:`load_config`). Import the names from this package, not from its modules.
"""

from __future__ import annotations

from stwind_companion.config.alarm import AlarmConfig
from stwind_companion.config.controller import (
    CONTROLLER_NAMES,
    AdaptiveAxisGains,
    AdaptiveStaConfig,
    AltitudeGains,
    ControllerConfig,
    EngagementConfig,
    HorizontalGains,
    ObserverConfig,
    PidConfig,
)
from stwind_companion.config.flight import (
    CircleMissionConfig,
    Figure8MissionConfig,
    HoverMissionConfig,
    LineMissionConfig,
    MissionConfig,
    SupervisorConfig,
    TelemetryChecksConfig,
)
from stwind_companion.config.link import LinkConfig, MavlinkConfig, StreamRatesConfig
from stwind_companion.config.loader import Config, config_dir, default_config_path, load_config
from stwind_companion.config.service import LoggingConfig, ReplayConfig, ReplayParamDefaults, ServiceConfig
from stwind_companion.config.vehicle import THRUST_TO_WEIGHT_RANGE, LimitsConfig, ThrustScaleConfig, VehicleConfig
from stwind_companion.typedconfig import ConfigError, replace_in

__all__ = [
    "CONTROLLER_NAMES",
    "THRUST_TO_WEIGHT_RANGE",
    "AdaptiveAxisGains",
    "AdaptiveStaConfig",
    "AlarmConfig",
    "AltitudeGains",
    "CircleMissionConfig",
    "Config",
    "ConfigError",
    "ControllerConfig",
    "EngagementConfig",
    "Figure8MissionConfig",
    "HorizontalGains",
    "HoverMissionConfig",
    "LimitsConfig",
    "LineMissionConfig",
    "LinkConfig",
    "LoggingConfig",
    "MavlinkConfig",
    "MissionConfig",
    "ObserverConfig",
    "PidConfig",
    "ReplayConfig",
    "ReplayParamDefaults",
    "ServiceConfig",
    "StreamRatesConfig",
    "SupervisorConfig",
    "TelemetryChecksConfig",
    "ThrustScaleConfig",
    "VehicleConfig",
    "config_dir",
    "default_config_path",
    "load_config",
    "replace_in",
]
