"""The companion as a program on the drone: its logs, its systemd service and log replay."""

from __future__ import annotations

from typing import Literal

from stwind_companion.typedconfig import num, schema


@schema
class LoggingConfig:
    """Flight logs: raw .tlog and the per-cycle CSV table."""

    log_dir: str
    tlog: bool
    csv: bool
    status_period_s: float = num(gt=0)


@schema
class ServiceConfig:
    """The companion as a systemd service: stop and restart safety, ``check``."""

    exit_mode: Literal["LAND", "BRAKE", "LOITER"]
    on_restart_in_flight: Literal["LAND", "BRAKE", "LOITER"]
    exit_confirm_timeout_s: float = num(gt=0)
    check_heartbeat_timeout_s: float = num(gt=0)
    check_rate_window_s: float = num(gt=0)
    check_min_rate_fraction: float = num(gt=0, le=1)


@schema
class ReplayParamDefaults:
    """ArduCopter's defaults for the parameters a log may lack (replay)."""

    mot_thst_hover: float = num(ge=0.125, le=0.6875)
    mot_thst_expo: float = num(ge=-1, le=1)
    mot_spin_min: float = num(ge=0, lt=1)
    mot_spin_max: float = num(gt=0, le=1)
    mot_pwm_min: float = num(gt=0)
    mot_pwm_max: float = num(gt=0)
    motor_count: int = num(ge=1, le=16)
    angle_max_deg: float = num(gt=0, lt=90)


@schema
class ReplayConfig:
    """Wind-force estimates from flight logs (``stwind-companion replay``)."""

    rate_hz: float = num(gt=0, le=1000)
    max_gap_s: float = num(gt=0)
    settle_s: float = num(ge=0)
    ground_thrust_fraction: float = num(gt=0, lt=1)
    ground_max_climb_m_s: float = num(gt=0)
    ground_hold_s: float = num(gt=0)
    learn_thrust_scale: bool
    hover_throttle: float = num(ge=0, lt=1)  # 0: the log's own
    threshold_scaling: Literal["none", "mass", "capacity"]
    tlog_thrust_source: Literal["auto", "attitude_target", "servo_output_raw", "vfr_hud"]
    param_defaults: ReplayParamDefaults
