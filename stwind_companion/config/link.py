"""The MAVLink connection: addresses, command timing, stream rates, link-loss handling."""

from __future__ import annotations

from stwind_companion.typedconfig import num, schema


@schema
class StreamRatesConfig:
    """Telemetry rates the companion requests on connect (docs/arducopter.md#telemetry-and-streams), Hz.

    0 leaves a message unrequested. ATTITUDE, LOCAL_POSITION_NED and EKF_STATUS_REPORT
    are required to fly; the others are used when they arrive.
    """

    attitude_hz: float = num(ge=0, le=400)
    local_position_ned_hz: float = num(ge=0, le=400)
    ekf_status_report_hz: float = num(ge=0, le=50)
    attitude_target_hz: float = num(ge=0, le=400)
    sys_status_hz: float = num(ge=0, le=50)
    global_position_int_hz: float = num(ge=0, le=400)
    sim_truth_hz: float = num(ge=0, le=50)


@schema
class MavlinkConfig:
    """The companion's MAVLink link (docs/arducopter.md#telemetry-and-streams, docs/arducopter.md#signing)."""

    connect: str
    baud: int = num(gt=0)
    source_system: int = num(ge=1, le=255)
    source_component: int = num(ge=1, le=255)
    target_system: int = num(ge=1, le=255)
    target_component: int = num(ge=1, le=255)
    heartbeat_rate_hz: float = num(gt=0, le=10)
    signing_key_file: str
    set_guid_options: bool
    command_timeout_s: float = num(gt=0)
    command_retries: int = num(ge=0, le=20)
    mode_confirm_timeout_s: float = num(gt=0)
    param_timeout_s: float = num(gt=0)
    publish_rate_hz: float = num(gt=0, le=50)
    streams: StreamRatesConfig


@schema
class LinkConfig:
    """Telemetry-loss handling: stop commanding, resume or land."""

    timeout_s: float = num(gt=0)
    resume_s: float = num(gt=0)
    land_retry_s: float = num(gt=0)
    latency_max_s: float = num(gt=0, le=2)
    latency_probe_period_s: float = num(gt=0)
