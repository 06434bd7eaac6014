"""What the companion does once connected: the supervisor's state machine and the missions."""

from __future__ import annotations

from typing import Literal

from stwind_companion.typedconfig import num, schema


@schema
class TelemetryChecksConfig:
    """Sanity checks that reject a telemetry sample instead of flying it."""

    max_attitude_age_s: float = num(gt=0)
    max_position_jump_m: float = num(gt=0)
    max_velocity_m_s: float = num(gt=0)
    position_reset_samples: int = num(ge=2)


@schema
class SupervisorConfig:
    """The companion's state machine: engage, take-off, landing, touchdown."""

    engage: Literal["auto", "on_guided"]
    ekf_required_flags: int = num(ge=0, le=65535)
    healthy_timeout_s: float = num(gt=0)
    arm_retry_s: float = num(gt=0)
    takeoff_timeout_s: float = num(gt=0)
    takeoff_reached_fraction: float = num(gt=0, le=1)
    airborne_altitude_m: float = num(gt=0)
    touchdown_altitude_m: float = num(gt=0)
    touchdown_speed_m_s: float = num(gt=0)
    touchdown_hold_s: float = num(ge=0)
    disarm_wait_s: float = num(ge=0)
    disarm_on_touchdown: bool
    checks: TelemetryChecksConfig


@schema
class HoverMissionConfig:
    duration_s: float = num(gt=0)


@schema
class CircleMissionConfig:
    radius_m: float = num(gt=0)
    period_s: float = num(gt=0)
    duration_s: float = num(gt=0)
    direction: float = num(ge=-1, le=1)


@schema
class Figure8MissionConfig:
    size_m: float = num(gt=0)
    period_s: float = num(gt=0)
    duration_s: float = num(gt=0)


@schema
class LineMissionConfig:
    offset_ned_m: tuple[float, float, float] = num()
    speed_m_s: float = num(gt=0)
    hold_s: float = num(ge=0)


@schema
class MissionConfig:
    """What the companion flies once engaged (trajectory.py)."""

    name: str
    altitude_m: float = num(gt=0, le=120)
    hover: HoverMissionConfig
    circle: CircleMissionConfig
    figure8: Figure8MissionConfig
    line: LineMissionConfig
