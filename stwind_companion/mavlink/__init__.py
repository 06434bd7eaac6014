"""The companion's MAVLink layer: thin, separately testable, no flight logic.

    from stwind_companion.mavlink import VehicleLink
    vehicle = VehicleLink.open(config, "udpin:0.0.0.0:14550")
    vehicle.wait_heartbeat(10.0)
    vehicle.setup_streams(config.mavlink.streams)
    sample = vehicle.pump(0.1)          # TelemetrySample | None

Import this package before anything else imports ``pymavlink.mavutil``: it selects
MAVLink 2 for the process.
"""

from stwind_companion.copter_modes import GUIDED_MODES, CopterMode, mode_name
from stwind_companion.mavlink.commands import CommandFailed, Transaction, TxStatus
from stwind_companion.mavlink.link import LinkError, MavlinkLink, VehicleClock, load_signing_key, parse_url
from stwind_companion.mavlink.setpoint import AttitudeSetpoint, SetpointEncoder, SetpointError
from stwind_companion.mavlink.telemetry import (
    MODE_GUIDED,
    MODE_LAND,
    TelemetryChecks,
    TelemetryDecoder,
    TelemetrySample,
    VehicleStatus,
)
from stwind_companion.mavlink.vehicle import EngageRefused, StreamReport, VehicleLink, land_capacity_n

__all__ = [
    "AttitudeSetpoint",
    "CommandFailed",
    "CopterMode",
    "EngageRefused",
    "GUIDED_MODES",
    "LinkError",
    "MODE_GUIDED",
    "MODE_LAND",
    "MavlinkLink",
    "SetpointEncoder",
    "SetpointError",
    "StreamReport",
    "TelemetryChecks",
    "TelemetryDecoder",
    "TelemetrySample",
    "Transaction",
    "TxStatus",
    "VehicleClock",
    "VehicleLink",
    "VehicleStatus",
    "land_capacity_n",
    "load_signing_key",
    "mode_name",
    "parse_url",
]
