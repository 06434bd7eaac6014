"""The outer-loop laws' gains and rates: super-twisting, observer and baselines (docs/method.md)."""

from __future__ import annotations

from typing import Literal

from stwind_companion.typedconfig import num, schema

CONTROLLER_NAMES = ("sta-observer", "sta", "adaptive-sta", "pid", "pid-observer")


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
