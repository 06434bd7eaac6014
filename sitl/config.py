"""The simulator's own configuration: the plant as it truly is, and the fake ArduCopter.

``sitl/defaults.yaml`` (package data) holds every key: the paper's quadrotor (Table I)
as the plant and ArduCopter 4.7's parameter defaults for the fake firmware. A user file
(``stwind-sitl --config``, ``stwind-companion sim|demo --sitl-config``, or a preset of
``config/vehicles/``) overrides any subset. Nothing here is what the companion knows of
its vehicle: that is the companion's own config (``config/default.yaml``), loaded by
the same generic loader (:mod:`stwind_companion.typedconfig`, docs/architecture.md#configuration).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from stwind_companion import frames
from stwind_companion.typedconfig import ConfigError, load_layers, num

DEFAULTS_PATH = Path(__file__).resolve().parent / "defaults.yaml"


@dataclass(frozen=True)
class VehicleConfig:
    """The simulated airframe (docs/method.md#plant): what the plant flies, not what the companion knows."""

    mass_kg: float = num(gt=0)
    arm_length_m: float = num(gt=0)
    inertia_kg_m2: tuple[float, float, float] = num(gt=0)
    thrust_coefficient_n_s2: float = num(gt=0)
    torque_coefficient_n_m_s2: float = num(gt=0)
    max_rotor_speed_rad_s: float = num(gt=0)
    min_rotor_speed_rad_s: float = num(ge=0)
    motor_time_constant_s: float = num(gt=0)
    rotor_inertia_kg_m2: float = num(ge=0)
    frame: Literal["plus", "x"]

    @property
    def weight_n(self) -> float:
        return self.mass_kg * frames.GRAVITY_M_S2

    @property
    def max_thrust_n(self) -> float:
        """Collective thrust with all four rotors at max speed."""
        return 4.0 * self.thrust_coefficient_n_s2 * self.max_rotor_speed_rad_s**2


@dataclass(frozen=True)
class ArduAttitudeGains:
    """ArduCopter-like attitude controller in the simulator (docs/arducopter.md#attitude-and-position-controllers)."""

    input_tc_s: float = num(ge=0)
    angle_p: float = num(gt=0)
    yaw_angle_p: float = num(gt=0)
    accel_max_deg_s2: float = num(gt=0)
    yaw_accel_max_deg_s2: float = num(gt=0)
    rate_p: float = num(ge=0)
    rate_i: float = num(ge=0)
    rate_d: float = num(ge=0)
    rate_imax: float = num(ge=0)
    rate_filter_hz: float = num(gt=0)
    yaw_rate_p: float = num(ge=0)
    yaw_rate_i: float = num(ge=0)
    yaw_rate_imax: float = num(ge=0)
    yaw_rate_filter_hz: float = num(gt=0)
    rate_max_deg_s: float = num(gt=0)


@dataclass(frozen=True)
class PaperAttitudeGains:
    """The paper's STA attitude laws (eqs. 30, 37, Table II), an inner-loop option."""

    lambda_rp: float = num(gt=0)
    k1_rp: float = num(ge=0)
    k2_rp: float = num(ge=0)
    lambda_yaw: float = num(gt=0)
    k1_yaw: float = num(ge=0)
    k2_yaw: float = num(ge=0)
    sat_eps_rad_s: float = num(ge=0)


@dataclass(frozen=True)
class DragConfig:
    """Aerodynamic drag on the air-relative velocity (docs/method.md#plant, wind as air velocity)."""

    linear_n_per_m_s: float = num(ge=0)
    quadratic_n_per_m2_s2: float = num(ge=0)


@dataclass(frozen=True)
class TurbulenceConfig:
    """Floors of the Dryden model for a hovering vehicle (MIL-F-8785C low altitude)."""

    min_airspeed_m_s: float = num(gt=0)
    min_altitude_m: float = num(gt=0)


@dataclass(frozen=True)
class NoiseConfig:
    """What the EKF-like state estimate adds to the truth (docs/method.md#plant, sensors)."""

    position_std_m: float = num(ge=0)
    position_wander_std_m: float = num(ge=0)
    position_wander_time_s: float = num(gt=0)
    position_bias_walk_m_per_sqrt_s: float = num(ge=0)
    position_delay_s: float = num(ge=0)
    velocity_std_m_s: float = num(ge=0)
    velocity_bias_ned_m_s: tuple[float, float, float] = num()
    velocity_heading_error_deg: float = num(ge=-10, le=10)
    velocity_delay_s: float = num(ge=0)
    attitude_std_rad: float = num(ge=0)
    rate_std_rad_s: float = num(ge=0)
    attitude_delay_s: float = num(ge=0)


@dataclass(frozen=True)
class SimConfig:
    """The simulated plant (sitl), shared by the in-process simulator and stwind-sitl."""

    physics_rate_hz: float = num(gt=0)
    telemetry_rate_hz: float = num(gt=0)
    inner_loop: Literal["ardupilot", "paper-sta"]
    thrust_expo: float = num(ge=0, lt=1)
    attitude: ArduAttitudeGains
    paper_attitude: PaperAttitudeGains
    drag: DragConfig
    turbulence: TurbulenceConfig
    noise: NoiseConfig
    seed: int = num(ge=0)


@dataclass(frozen=True)
class AutopilotBootConfig:
    """The fake firmware's start-up timeline, s of sim time after boot (reference, observed)."""

    ready_s: float = num(ge=0)
    ekf_attitude_s: float = num(ge=0)
    gps_detected_s: float = num(ge=0)
    ekf_origin_s: float = num(ge=0)
    arm_ready_s: float = num(ge=0)
    ekf_position_s: float = num(ge=0)

    def __post_init__(self) -> None:
        order = (self.ready_s, self.ekf_attitude_s, self.ekf_origin_s, self.arm_ready_s, self.ekf_position_s)
        if list(order) != sorted(order) or self.gps_detected_s > self.ekf_position_s:
            raise ConfigError(
                "autopilot.boot: times must satisfy ready_s <= ekf_attitude_s <= ekf_origin_s <= arm_ready_s"
                " <= ekf_position_s and gps_detected_s <= ekf_position_s"
            )


@dataclass(frozen=True)
class LandDetectorConfig:
    """ArduCopter's land detector (land_detector.cpp) as the fake firmware runs it."""

    trigger_s: float = num(gt=0)
    max_climb_rate_m_s: float = num(gt=0)
    max_accel_m_s2: float = num(gt=0)
    throttle_low_fraction_of_hover: float = num(gt=0, lt=1)
    max_lean_deg: float = num(gt=0, lt=90)
    disarm_after_s: float = num(ge=0)


@dataclass(frozen=True)
class AutopilotFaultsConfig:
    """Fault injection of the fake autopilot's links and state estimate."""

    drop_in_fraction: float = num(ge=0, le=1)
    drop_out_fraction: float = num(ge=0, le=1)
    corrupt_in_fraction: float = num(ge=0, le=1)
    corrupt_out_fraction: float = num(ge=0, le=1)
    latency_s: float = num(ge=0)
    link_cut_start_s: float = num(ge=0)
    link_cut_duration_s: float = num(ge=0)
    gps_glitch_start_s: float = num(ge=0)
    gps_glitch_duration_s: float = num(ge=0)
    gps_glitch_offset_m: tuple[float, float, float] = num()
    ekf_unhealthy_start_s: float = num(ge=0)
    ekf_unhealthy_duration_s: float = num(ge=0)
    seed: int = num(ge=0)


@dataclass(frozen=True)
class PositionControlConfig:
    """The fake firmware's AC_PosControl (PSC_* parameters in SI) and its thrust range."""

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
    thrust_min_fraction: float = num(ge=0, lt=1)
    thrust_max_fraction: float = num(gt=0, le=1)


@dataclass(frozen=True)
class AutopilotConfig:
    """The fake ArduCopter (sitl.autopilot / sitl.server): parameters it boots with."""

    sysid: int = num(ge=1, le=255)
    component_id: int = num(ge=1, le=255)
    loop_rate_hz: float = num(gt=0, le=1000)
    heartbeat_hz: float = num(gt=0)
    timesync_interval_s: float = num(gt=0)
    home: tuple[float, float, float] = num()
    guid_options: int = num(ge=0)
    guid_timeout_s: float = num(ge=0.1, le=5)
    angle_max_deg: float = num(ge=10, le=80)
    land_speed_m_s: float = num(gt=0)
    land_speed_high_m_s: float = num(ge=0)
    land_alt_low_m: float = num(ge=0)
    disarm_delay_s: float = num(ge=0)
    wpnav_speed_m_s: float = num(gt=0)
    wpnav_accel_m_s2: float = num(gt=0)
    wpnav_speed_up_m_s: float = num(gt=0)
    wpnav_speed_dn_m_s: float = num(gt=0)
    wpnav_accel_z_m_s2: float = num(gt=0)
    rtl_alt_m: float = num(ge=0)
    mot_thst_hover: float = num(ge=0.125, le=0.6875)
    mot_thst_expo: float = num(ge=0, le=0.95)
    mot_hover_learn: int = num(ge=0, le=2)
    arming_delay_s: float = num(ge=0)
    spool_time_s: float = num(ge=0)
    fs_ekf_thresh: float = num(gt=0)
    lockstep_timeout_s: float = num(gt=0)
    signing_key_hex: str
    companion_watchdog: bool
    psc: PositionControlConfig
    boot: AutopilotBootConfig
    land_detector: LandDetectorConfig
    faults: AutopilotFaultsConfig


@dataclass(frozen=True)
class SitlConfig:
    """Everything the simulator needs: plant (``vehicle``, ``sim``) and fake firmware (``autopilot``)."""

    vehicle: VehicleConfig
    sim: SimConfig
    autopilot: AutopilotConfig
    source_files: tuple[str, ...] = ()


def load_sitl_config(
    path: str | Path | Sequence[str | Path] | None = None, overrides: dict | None = None
) -> SitlConfig:
    """``sitl/defaults.yaml``, then the file(s) ``path`` and ``overrides`` on top; checked.

    Raises :class:`~stwind_companion.typedconfig.ConfigError` naming the file and the key.
    """
    cfg, origins = load_layers(SitlConfig, DEFAULTS_PATH, path, overrides)
    v, sim, ap = cfg.vehicle, cfg.sim, cfg.autopilot
    if v.min_rotor_speed_rad_s >= v.max_rotor_speed_rad_s:
        raise origins.error("vehicle.min_rotor_speed_rad_s", "must be below vehicle.max_rotor_speed_rad_s")
    if v.max_thrust_n <= v.weight_n:
        raise origins.error(
            "vehicle.max_rotor_speed_rad_s",
            f"max thrust 4 Kf w_max^2 = {v.max_thrust_n:.1f} N does not lift the weight {v.weight_n:.1f} N",
        )
    if sim.telemetry_rate_hz > sim.physics_rate_hz:
        raise origins.error(
            "sim.telemetry_rate_hz", "must not exceed sim.physics_rate_hz (estimates are made on physics steps)"
        )
    steps = sim.physics_rate_hz / ap.loop_rate_hz
    if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
        raise origins.error("autopilot.loop_rate_hz", f"must divide sim.physics_rate_hz ({sim.physics_rate_hz:g} Hz)")
    if ap.psc.thrust_min_fraction >= ap.psc.thrust_max_fraction:
        raise origins.error("autopilot.psc.thrust_min_fraction", "must be below autopilot.psc.thrust_max_fraction")
    return cfg
