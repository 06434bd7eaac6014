"""Closed loop in one process: controller on the sensed state, sitl plant, wind.

The controller runs at ``controller.rate_hz`` on the plant's state estimate (with noise
and delay when on), its dt taken from the estimate's own timestamps; the plant
integrates at the simulator config's ``sim.physics_rate_hz``. With no autopilot in between, the thrust goes to
the plant as T / T_max (the linearized collective the real mixer would produce). The
same plant code serves the MAVLink fake autopilot.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from stwind_companion.alarm import WindAlarm
from stwind_companion.control import Reference, make_controller
from stwind_companion.frames import GRAVITY_M_S2, quaternion_from_euler
from stwind_companion.simulation.configs import check_pair, default_plant
from stwind_companion.simulation.scenarios import WIND_DIRECTION_NED, Scenario, WindSpec
from stwind_companion.trajectory import join_from_state

log = logging.getLogger(__name__)

LAND_SPEED_M_S = 0.5
"""Descent rate after the wind alarm in the in-process runs (ArduCopter LAND_SPEED)."""
_DROP_STREAM = 0x64726F70
"""Mixed into the run's seed for the dropped-telemetry draws: a stream of its own, apart
from the noise's and the turbulence's."""


@dataclass
class RunLog:
    """Time series of one run (one row per controller cycle)."""

    controller: str
    time_s: np.ndarray
    position_ned: np.ndarray  # (N, 3) true position
    reference_ned: np.ndarray  # (N, 3)
    velocity_ned: np.ndarray  # (N, 3) true velocity
    attitude_rad: np.ndarray  # (N, 3) true roll, pitch, yaw
    command: np.ndarray  # (N, 4) roll_r, pitch_r, yaw_r (rad), thrust (N)
    force_estimate_n: np.ndarray  # (N, 2) controller's F_hat (0 without observer)
    force_true_n: np.ndarray  # (N, 3) true wind force on the vehicle
    landing: np.ndarray  # (N,) bool, descending after the alarm
    alarm_levels_n: tuple[float, float]  # (warning, alarm) the run's alarm used
    alarm_time_s: float | None
    warnings: int
    alarms: int
    landed: bool | None

    @property
    def thrust_n(self) -> np.ndarray:
        return self.command[:, 3]

    @property
    def tilt_rad(self) -> np.ndarray:
        return np.arccos(np.clip(np.cos(self.command[:, 0]) * np.cos(self.command[:, 1]), -1.0, 1.0))


def build_wind(spec: WindSpec, plant_config, seed: int):
    """The plant's wind model for a scenario's :class:`WindSpec` (``plant_config``: the simulator's)."""
    from sitl.plant import force_profiles as profiles
    from sitl.plant import wind

    if spec.direction_deg is None:
        dx, dy = WIND_DIRECTION_NED
    else:
        dx, dy = math.cos(math.radians(spec.direction_deg)), math.sin(math.radians(spec.direction_deg))
    if spec.kind == "force_ramp":
        force = (spec.magnitude_n * dx, spec.magnitude_n * dy, 0.0)
        profile = profiles.RampForce(force, spec.start_s, spec.ramp_s)
        if spec.gust_n:
            peak = (spec.gust_n * dx, spec.gust_n * dy, 0.0)
            if spec.gust_shape == "one-minus-cosine":
                gust = profiles.OneMinusCosineGust(peak, spec.gust_start_s, spec.gust_duration_s)
            elif spec.gust_shape == "step":
                end = spec.gust_start_s + spec.gust_duration_s
                gust = profiles.SumForce(
                    profiles.StepForce(peak, spec.gust_start_s), profiles.StepForce((-peak[0], -peak[1], 0.0), end)
                )
            else:
                raise ValueError(f"unknown gust shape {spec.gust_shape!r}")
            profile = profiles.SumForce(profile, gust)
        return wind.ForceWind(profile)
    if spec.gust_n:
        raise ValueError("a gust is a force profile: it needs wind kind force_ramp")
    if spec.kind == "air":
        drag = wind.DragModel.from_config(plant_config.sim.drag)
        speed = drag.wind_speed_for_force(spec.magnitude_n)
        # Dryden's W20 (wind at 20 ft) taken as the mean wind itself at these heights.
        turbulence = wind.make_dryden(plant_config, speed * spec.turbulence_scale, seed) if spec.turbulence else None
        return wind.AirVelocityWind((speed * dx, speed * dy, 0.0), drag, turbulence)
    raise ValueError(f"unknown wind kind {spec.kind!r}")


def run_scenario(
    config,
    scenario: Scenario,
    controller: str,
    wind_n: float | None = None,
    noise: bool | None = None,
    seed: int | None = None,
    duration_s: float | None = None,
    plant_config=None,
    throttle_scale: float = 1.0,
    telemetry_drop_rate: float = 0.0,
) -> RunLog:
    """Fly ``scenario`` with the named controller; deterministic for a given seed.

    ``config`` is the companion's; ``plant_config`` the simulator's (a
    :class:`~sitl.config.SitlConfig`: the vehicle as it truly is, default
    :func:`~stwind_companion.simulation.configs.default_plant`), whose ANGLE_MAX sets
    the alarm levels as the autopilot's would on connect. ``throttle_scale`` multiplies
    the throttle the plant receives, as a stale hover throttle in the thrust mapping does.

    ``telemetry_drop_rate``: the fraction of the estimates the controller does not get
    (each cycle's, bar the first, drawn from the run's seed), as telemetry lost on the
    link: no control cycle then, the plant holds the last setpoint, and the next cycle's
    dt spans the gap. The rows go on every period (truth, reference, the held command).
    """
    from sitl.plant.quadrotor import SimulatedQuadrotor

    plant_config = default_plant() if plant_config is None else plant_config
    check_pair(config, plant_config)
    wind_n = scenario.default_wind_n if wind_n is None else wind_n
    noise = scenario.noise_default if noise is None else noise
    seed = plant_config.sim.seed if seed is None else seed
    duration = scenario.duration_s if duration_s is None else duration_s
    traj = scenario.make_trajectory()
    quad = SimulatedQuadrotor(
        plant_config,
        build_wind(scenario.make_wind(wind_n), plant_config, seed),
        noise=noise,
        seed=seed,
        initial_position_ned=scenario.initial_position_ned,
    )
    ctl = make_controller(controller, config)
    alarm = WindAlarm.from_config(config, math.radians(plant_config.autopilot.angle_max_deg))
    period = 1.0 / config.controller.rate_hz
    n = int(round(duration / period)) + 1
    # one row per cycle into Python lists (a numpy row write costs ~1 us, seven per cycle)
    t_log: list[float] = []
    rows: tuple[list, ...] = ([], [], [], [], [], [], [])
    p_log, r_log, v_log, a_log, c_log, f_log, ft_log = rows
    landing: list[bool] = []
    land_from: tuple[float, Reference] | None = None
    landed = None if not scenario.land_on_alarm else False
    last_time = None
    mass_g = config.vehicle.mass_kg * GRAVITY_M_S2
    drops = np.random.default_rng([seed, _DROP_STREAM]) if telemetry_drop_rate > 0.0 else None
    for k in range(n):
        received = k == 0 or drops is None or drops.random() >= telemetry_drop_rate
        t = quad.time_s
        if received:
            state = quad.estimate().to_vehicle_state()
            dt = period if last_time is None else state.time_s - last_time
            last_time = state.time_s
        if k == 0:  # engage bumplessly on the hovering vehicle (docs/method.md#engagement)
            traj = join_from_state(traj, state, t, config.controller.engagement)
            cc = math.cos(state.roll) * math.cos(state.pitch)
            ctl.engage(state, traj.reference(t), mass_g / cc)
        ref = traj.reference(t)
        if land_from is not None:
            t0, ref0 = land_from
            z = min(0.5, ref0.position_ned[2] + LAND_SPEED_M_S * (t - t0))  # down to below ground
            ref = Reference((ref0.position_ned[0], ref0.position_ned[1], z), (0.0, 0.0, LAND_SPEED_M_S), yaw=ref0.yaw)
        if received:
            cmd = ctl.update(state, ref, dt)
            force_estimate = ctl.wind_force_estimate_n
            event = alarm.update(t, force_estimate)
            if event is not None:
                log.info("%s t=%.2f s: %s", controller, t, event.message())
                if alarm.alarmed and scenario.land_on_alarm and land_from is None:
                    land_from = (t, ref)
        truth = quad.truth
        t_log.append(t)
        p_log.append(truth.position_ned)
        r_log.append(ref.position_ned)
        v_log.append(truth.velocity_ned)
        a_log.append((truth.roll, truth.pitch, truth.yaw))
        c_log.append((cmd.roll, cmd.pitch, cmd.yaw, cmd.thrust_n))
        f_log.append(force_estimate)
        ft_log.append(quad.wind_force_n)
        landing.append(land_from is not None)
        if land_from is not None and truth.on_ground:
            landed = True
            break
        if received:
            quad.set_attitude_target(
                quaternion_from_euler(cmd.roll, cmd.pitch, cmd.yaw), throttle_scale * cmd.thrust_n / quad.max_thrust_n
            )
        quad.advance(period)
    p, r, v, a, c, f, ft = (np.array(x, dtype=float).reshape(len(x), w) for x, w in zip(rows, (3, 3, 3, 3, 4, 2, 3)))
    return RunLog(
        controller,
        np.array(t_log),
        p,
        r,
        v,
        a,
        c,
        f,
        ft,
        np.array(landing, dtype=bool),
        (alarm.warn_force_n, alarm.alarm_force_n),
        alarm.alarm_time_s,
        alarm.warning_episodes,
        int(alarm.alarmed),
        landed,
    )
