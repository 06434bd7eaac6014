"""The companion's configuration: typed, validated, loaded once (the drone's config file).

The single source of default values is ``config/default.yaml``; the dataclasses below
carry no defaults, so a key missing there is an error rather than a silent fallback.
A user file overrides any subset of keys on top of the defaults; the generic loader
(:mod:`stwind_companion.typedconfig`, shared with the simulator's own config in
``sitl.config``) names the offending key and file in every :class:`ConfigError`.

The vehicle is described by what its owner knows (docs/method.md#vehicle-profile): the
mass, optionally its max thrust or thrust-to-weight. What the autopilot knows (hover
throttle, thrust curve, ANGLE_MAX) is read from it on connect; the thrust limits are
fractions of the weight and of the max thrust, the wind-alarm levels fractions of LAND's
capacity m g tan(ANGLE_MAX), both resolved to newtons here or on connect.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

from stwind_companion import frames
from stwind_companion.typedconfig import (
    ConfigError,
    Origins,
    as_paths,
    load_layers,
    num,
    read_yaml,
    replace_in,
    schema,
)

__all__ = [
    "CONTROLLER_NAMES",
    "Config",
    "ConfigError",
    "config_dir",
    "default_config_path",
    "load_config",
    "replace_in",
]

CONTROLLER_NAMES = ("sta-observer", "sta", "adaptive-sta", "pid", "pid-observer")

THRUST_TO_WEIGHT_RANGE = (1.2, 6.0)
"""Thrust-to-weight ratios a flyable multicopter has: below 1.2 there is no margin to
climb or tilt into wind, above 6 the figure is a typo (racing quads reach ~10 but carry
no companion)."""


# --- schema -----------------------------------------------------------------------------


@schema
class VehicleConfig:
    """The vehicle as its owner knows it (docs/method.md#vehicle-profile).

    ``mass_kg`` is the one figure every owner must give (take-off mass, weighed).
    ``max_thrust_n`` (the sum of the motors' static thrust at full throttle, from the
    motor/prop tables) overrides ``thrust_to_weight``, the ratio assumed otherwise;
    after loading both hold the same, resolved figure.
    """

    mass_kg: float = num()
    thrust_to_weight: float = num(gt=0)
    max_thrust_n: float | None = num(gt=0)

    @property
    def weight_n(self) -> float:
        return self.mass_kg * frames.GRAVITY_M_S2


@schema
class AltitudeGains:
    """Altitude super-twisting law (docs/method.md#altitude-law, paper eqs. 19-29)."""

    lambda_z: float = num(gt=0)
    k1: float = num(ge=0)
    k2: float = num(ge=0)
    sat_eps_m_s: float = num(ge=0)


@schema
class HorizontalGains:
    """Smooth second-order sliding-mode horizontal law (docs/method.md#horizontal-law, paper eqs. 38-50)."""

    kp: float = num(gt=0)
    k1: float = num(ge=0)
    k2: float = num(ge=0)
    sat_eps_m_s: float = num(ge=0)


@schema
class ObserverConfig:
    """Super-twisting wind-force observer (docs/method.md#observer, paper Table III)."""

    gains_x: tuple[float, float, float] = num(gt=0)
    gains_y: tuple[float, float, float] = num(gt=0)
    deadband_n: float = num(ge=0)


@schema
class AdaptiveAxisGains:
    """One channel of the adaptive-gain STA (docs/method.md#baselines, Shtessel-Taleb-Plestan 2012)."""

    lambda_: float = num(gt=0)
    omega: float = num(gt=0)
    eta: float = num(gt=0)
    epsilon: float = num(gt=0)
    mu: float = num(gt=0)
    alpha_min: float = num(gt=0)
    alpha_max: float = num(gt=0)
    alpha_initial: float = num(gt=0)
    sat_eps_m_s: float = num(ge=0)


@schema
class AdaptiveStaConfig:
    x: AdaptiveAxisGains
    y: AdaptiveAxisGains
    z: AdaptiveAxisGains


@schema
class PidConfig:
    """ArduCopter-like AC_PosControl cascade (docs/method.md#baselines), SI units."""

    pos_xy_p: float = num(ge=0)
    vel_xy_p: float = num(ge=0)
    vel_xy_i: float = num(ge=0)
    vel_xy_d: float = num(ge=0)
    vel_xy_imax_m_s2: float = num(ge=0)
    vel_xy_filter_hz: float = num(gt=0)
    pos_z_p: float = num(ge=0)
    vel_z_p: float = num(ge=0)
    vel_z_i: float = num(ge=0)
    vel_z_imax_m_s2: float = num(ge=0)


@schema
class EngagementConfig:
    """How the reference joins the mission from the vehicle's state (trajectory.Join)."""

    accel_max_m_s2: float = num(gt=0, le=20)
    jerk_max_m_s3: float = num(gt=0, le=100)


@schema
class ControllerConfig:
    name: Literal["sta-observer", "sta", "adaptive-sta", "pid", "pid-observer"]
    rate_hz: float = num(gt=0, le=1000)
    altitude: AltitudeGains
    horizontal: HorizontalGains
    observer: ObserverConfig
    adaptive_sta: AdaptiveStaConfig
    pid: PidConfig
    engagement: EngagementConfig
    latency_compensation: Literal["measured", "off"]
    attitude_time_constant_s: float = num(gt=0, le=2)


@schema
class LimitsConfig:
    """Hard limits on every command the controllers produce.

    The thrust range is given relative to the vehicle: ``thrust_min_fraction_of_weight``
    of its weight and ``thrust_max_fraction_of_max_thrust`` of its max thrust; the
    ``thrust_min_n`` / ``thrust_max_n`` keys (null by default) override them in N. After
    loading ``thrust_min_n`` / ``thrust_max_n`` hold the resolved newtons.
    """

    angle_max_deg: float = num(gt=0, lt=80)
    thrust_min_fraction_of_weight: float = num(gt=0, lt=1)
    thrust_max_fraction_of_max_thrust: float = num(gt=0, lt=1)
    thrust_min_n: float | None = num(gt=0)
    thrust_max_n: float | None = num(gt=0)
    tilt_rate_max_deg_s: float = num(gt=0, le=2000)
    thrust_range_time_s: float = num(gt=0, le=10)

    @property
    def angle_max_rad(self) -> float:
        return math.radians(self.angle_max_deg)

    @property
    def tilt_rate_max_rad_s(self) -> float:
        return math.radians(self.tilt_rate_max_deg_s)

    @property
    def thrust_rate_max_n_s(self) -> float:
        """Fastest thrust change commanded: the whole range in ``thrust_range_time_s``."""
        if self.thrust_min_n is None or self.thrust_max_n is None:
            raise ValueError("limits.thrust_min_n / thrust_max_n are resolved to N by load_config")
        return (self.thrust_max_n - self.thrust_min_n) / self.thrust_range_time_s


@schema
class ThrustScaleConfig:
    """Online thrust-scale estimate (docs/method.md#thrust-mapping): corrects a stale MOT_THST_HOVER."""

    time_constant_s: float = num(gt=0)
    max_correction: float = num(gt=0, lt=1)
    max_accel_m_s2: float = num(gt=0)


@schema
class AlarmConfig:
    """Wind alarm thresholds on |F_hat_xy| (docs/method.md#wind-alarm).

    By default the levels are fractions of LAND's capacity m g tan(ANGLE_MAX), with the
    ANGLE_MAX the autopilot reports on connect: they fit any vehicle. ``warn_force_n``
    and ``alarm_force_n`` (both, or neither; null by default) fix them in N instead.
    """

    warn_fraction: float = num(gt=0, lt=1)
    warn_hold_s: float = num(ge=0)
    alarm_fraction: float = num(gt=0, lt=1)
    alarm_hold_s: float = num(ge=0)
    warn_force_n: float | None = num(gt=0)
    alarm_force_n: float | None = num(gt=0)

    @property
    def relative(self) -> bool:
        """True when the levels follow the capacity (no explicit newtons)."""
        return self.alarm_force_n is None

    def levels_n(self, mass_kg: float, angle_max_rad: float) -> tuple[float, float]:
        """(warning, alarm) in N for a vehicle of ``mass_kg`` whose LAND leans up to ``angle_max_rad``."""
        if self.warn_force_n is not None and self.alarm_force_n is not None:  # the loader wants both or neither
            return self.warn_force_n, self.alarm_force_n
        capacity = mass_kg * frames.GRAVITY_M_S2 * math.tan(angle_max_rad)  # what LAND holds
        return self.warn_fraction * capacity, self.alarm_fraction * capacity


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


# --- loading ----------------------------------------------------------------------------

_REPO_CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"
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
