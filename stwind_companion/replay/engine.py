"""Replay a :class:`FlightLog` through the live wind observer and wind alarm.

The estimate is the controller's own: :class:`~stwind_companion.control.observer.WindObserver`
in its velocity form (docs/method.md#observer), fed the measured NED velocity and the horizontal
thrust acceleration a_thr = -(T/m) (R e3)_xy of :func:`thrust_acceleration_xy`, with
the gains of ``controller.observer``; F_hat = m z1. The log is resampled onto the fixed
step ``replay.rate_hz`` (see :mod:`.series`), so the observer runs with the step it has
in flight; a hole longer than ``replay.max_gap_s`` restarts it.

Thrust: T = m g (T / (m g))_log k, where k is learned from the vertical dynamics by the
companion's own :class:`~stwind_companion.control.thrust.ThrustScaleEstimator`
(docs/method.md#thrust-mapping, ``thrust_scale`` config) while the autopilot says the vehicle flies: the
hover throttle a log reports can be stale by 5-25 % (the shared SITL logs say 0.39
while the vehicle hovered at ~0.367), and a mis-scaled thrust mis-scales F_hat by the
same factor. ``replay.learn_thrust_scale: false`` keeps k = 1.

Truth: where the log carries the true force (the fake autopilot's, see :mod:`.tlog`) it
is resampled alongside, for scoring the estimate ``replay.settle_s`` after each take-off
or observer restart (:mod:`.summary`).

Mass: F_hat in N needs the vehicle's mass (``--mass-kg`` or ``vehicle.mass_kg``);
F_hat / m in m/s^2 does not (the observer is linear in m). The alarm levels of the
config are set for ``vehicle.mass_kg`` (fractions of its LAND capacity, or fixed N);
``replay.threshold_scaling`` maps them to the logged vehicle (:func:`alarm_thresholds`). The
:class:`~stwind_companion.alarm.WindAlarm` is the app's, restarted at each take-off
and fed only in flight (on the ground the estimate measures the ground's reaction).
Flying is the autopilot's land detector, overruled where the vertical thrust is far
below the weight with no vertical motion (``replay.ground_*``): in a strong wind
ArduCopter's detector may never fire after touchdown (docs/arducopter.md#land-and-the-land-detector).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from stwind_companion.alarm import AlarmEvent, AlarmLevel, WindAlarm
from stwind_companion.config import replace_in
from stwind_companion.control.observer import WindObserver, thrust_acceleration_xy
from stwind_companion.control.thrust import ThrustScaleEstimator
from stwind_companion.frames import GRAVITY_M_S2, cdeg_to_rad, deg_to_rad, rad_to_deg
from stwind_companion.replay.series import FlightLog, LogError, resample

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AlarmThresholds:
    """The config's alarm levels as applied to the logged vehicle (N)."""

    scaling: str
    factor: float
    warn_force_n: float
    warn_hold_s: float
    alarm_force_n: float
    alarm_hold_s: float
    angle_max_deg: float | None  # the logged vehicle's tilt limit ("capacity" scaling)
    capacity_n: float | None  # m g tan(angle_max)


def log_angle_max_rad(params: dict[str, float]) -> float | None:
    """ATC_ANGLE_MAX (deg, Copter 4.7) or ANGLE_MAX (cdeg, older) from the log."""
    if "ATC_ANGLE_MAX" in params:
        return deg_to_rad(params["ATC_ANGLE_MAX"])
    if "ANGLE_MAX" in params:
        return cdeg_to_rad(params["ANGLE_MAX"])
    return None


def alarm_thresholds(config, mass_kg: float, params: dict[str, float], warnings: list[str]) -> AlarmThresholds:
    """Scale ``alarm.*`` (set for ``vehicle.mass_kg``) to a vehicle of ``mass_kg``.

    The config's own levels are those its vehicle would get from the logged autopilot's
    ATC_ANGLE_MAX / ANGLE_MAX (fractions of its capacity, or the fixed newtons); then

    - ``none``: those levels in N;
    - ``mass``: the same levels in m/s^2 (x mass / vehicle.mass_kg);
    - ``capacity``: the same fractions of the tilt capacity m g tan(angle_max) of the
      logged vehicle (docs/method.md#wind-alarm); fixed newtons count as fractions of the
      config's vehicle at ``limits.angle_max_deg``.
    """
    a, rc = config.alarm, config.replay
    angle = log_angle_max_rad(params)
    if angle is None:
        angle = deg_to_rad(rc.param_defaults.angle_max_deg)
        if rc.threshold_scaling == "capacity":
            warnings.append(
                f"no ATC_ANGLE_MAX / ANGLE_MAX in the log: assuming {rc.param_defaults.angle_max_deg:g} deg"
                " (config replay.param_defaults.angle_max_deg)"
            )
    capacity = mass_kg * GRAVITY_M_S2 * math.tan(angle)
    warn, alarm = a.levels_n(config.vehicle.mass_kg, angle)
    if rc.threshold_scaling == "none":
        factor = 1.0
    elif rc.threshold_scaling == "mass":
        factor = mass_kg / config.vehicle.mass_kg
    else:
        own_angle = angle if a.relative else config.limits.angle_max_rad
        factor = capacity / (config.vehicle.weight_n * math.tan(own_angle))
    return AlarmThresholds(
        rc.threshold_scaling,
        factor,
        warn * factor,
        a.warn_hold_s,
        alarm * factor,
        a.alarm_hold_s,
        rad_to_deg(angle),
        capacity,
    )


@dataclass
class ReplayResult:
    """Per-sample replay output on the fixed grid, NED, SI."""

    flight: FlightLog
    mass_kg: float
    mass_source: str
    thresholds: AlarmThresholds
    rate_hz: float
    time_s: np.ndarray  # (N,)
    valid: np.ndarray  # (N,) bool: every channel had data around this time
    velocity_ned: np.ndarray  # (N, 3) m/s
    attitude_rad: np.ndarray  # (N, 3) roll, pitch, yaw
    thrust_n: np.ndarray  # (N,) T used in the observer's known input
    thrust_scale: np.ndarray  # (N,) learned k
    force_n: np.ndarray  # (N, 2) F_hat x, y (NaN where invalid)
    mode: list[str]
    armed: np.ndarray  # (N,) bool
    flying: np.ndarray  # (N,) bool: the autopilot says so, and no ground contact seen
    alarm_level: np.ndarray  # (N,) int, AlarmLevel
    settled: np.ndarray  # (N,) bool: replay.settle_s past a take-off and an observer restart
    true_force_n: np.ndarray | None = None  # (N, 2) logged truth (NaN where none), if the log has it
    events: list[AlarmEvent] = field(default_factory=list)

    @property
    def accel_m_s2(self) -> np.ndarray:
        """F_hat / m, (N, 2)."""
        return self.force_n / self.mass_kg

    @property
    def force_magnitude_n(self) -> np.ndarray:
        return np.hypot(self.force_n[:, 0], self.force_n[:, 1])

    @property
    def warnings(self) -> list[str]:
        return self.flight.warnings


def replay_flight(flight: FlightLog, config, mass_kg: float, mass_source: str) -> ReplayResult:
    """Run the observer (and the thrust-scale estimate and the alarm) over the log."""
    rc = config.replay
    channels = (flight.velocity, flight.attitude, flight.thrust_ratio)
    for ch in channels:
        if len(ch) < 2:
            raise LogError(f"{flight.path}: too few usable {ch.source} samples ({len(ch)})")
    t0 = max(float(ch.time_s[0]) for ch in channels)
    t1 = min(float(ch.time_s[-1]) for ch in channels)
    dt = 1.0 / rc.rate_hz
    if t1 - t0 < dt:
        raise LogError(f"{flight.path}: {', '.join(ch.source for ch in channels)} do not overlap in time")
    grid = t0 + dt * np.arange(int(math.floor((t1 - t0) / dt)) + 1)
    vel, ok_v = resample(flight.velocity, grid, rc.max_gap_s)
    att, ok_a = resample(flight.attitude, grid, rc.max_gap_s, unwrap_columns=(2,))
    ratio, ok_t = resample(flight.thrust_ratio, grid, rc.max_gap_s)
    valid = ok_v & ok_a & ok_t
    flying = np.array(flight.flying.at(grid), dtype=bool)
    armed = np.array(flight.armed.at(grid), dtype=bool)

    observer = WindObserver.from_config(replace_in(config, "vehicle.mass_kg", mass_kg))
    ts = config.thrust_scale
    scale_estimator = ThrustScaleEstimator(mass_kg, ts.time_constant_s, ts.max_correction, ts.max_accel_m_s2)
    thresholds = alarm_thresholds(config, mass_kg, flight.params, flight.warnings)
    alarm = WindAlarm(
        thresholds.warn_force_n, thresholds.warn_hold_s, thresholds.alarm_force_n, thresholds.alarm_hold_s
    )

    n = grid.size
    settled = np.zeros(n, dtype=bool)
    started_s = -math.inf  # the observer's last restart or the last take-off
    force = np.full((n, 2), np.nan)
    thrust = np.full(n, np.nan)
    scale_k = np.ones(n)
    level = np.zeros(n, dtype=int)
    events: list[AlarmEvent] = []
    weight = mass_kg * GRAVITY_M_S2
    scale = 1.0
    restart = True
    learned_prev = False
    was_flying = False
    low_since = None
    for k in range(n):
        if not valid[k]:
            restart = True
            learned_prev = False
            scale_k[k] = scale
            continue
        if restart:
            observer.reset()
            restart = False
            started_s = grid[k]
        roll, pitch, yaw = att[k]
        thrust_raw = weight * ratio[k, 0]
        # ground contact the autopilot did not report: airborne, a vertical thrust below
        # ground_thrust_fraction of the weight would drop the vehicle at >= 0.4 g, so it
        # cannot last ground_hold_s while |vd| stays small (in wind ArduCopter's land
        # detector may never fire after touchdown, docs/arducopter.md#land-and-the-land-detector)
        low = (
            thrust_raw * scale * math.cos(roll) * math.cos(pitch) < rc.ground_thrust_fraction * weight
            and abs(vel[k, 2]) < rc.ground_max_climb_m_s
        )
        low_since = (low_since if low_since is not None else grid[k]) if low else None
        if low_since is not None and grid[k] - low_since >= rc.ground_hold_s:
            flying[k] = False
        if flying[k] and not was_flying:
            started_s = max(started_s, grid[k])
        settled[k] = grid[k] - started_s >= rc.settle_s
        learning = rc.learn_thrust_scale and flying[k] and not low
        if learning:
            scale = scale_estimator.update(vel[k, 2], thrust_raw, roll, pitch, dt if learned_prev else 0.0)
        learned_prev = learning
        thrust[k] = thrust_raw * scale
        scale_k[k] = scale
        observer.update((vel[k, 0], vel[k, 1]), thrust_acceleration_xy(thrust[k], mass_kg, roll, pitch, yaw), dt)
        force[k] = observer.wind_force_estimate_n
        if flying[k]:
            if not was_flying:
                alarm.reset()  # each take-off starts a new flight for the alarm
            event = alarm.update(float(grid[k]), (force[k, 0], force[k, 1]))
            if event is not None:
                events.append(event)
            level[k] = int(alarm.level)
        was_flying = bool(flying[k])
    for event in events:
        log.info("%.2f s: %s", event.time_s, event.message())
    truth = None
    if flight.true_force is not None and len(flight.true_force) >= 2:
        truth, ok_truth = resample(flight.true_force, grid, rc.max_gap_s)
        truth[~ok_truth] = np.nan
    return ReplayResult(
        flight=flight,
        mass_kg=mass_kg,
        mass_source=mass_source,
        thresholds=thresholds,
        rate_hz=rc.rate_hz,
        time_s=grid,
        valid=valid,
        velocity_ned=vel,
        attitude_rad=att,
        thrust_n=thrust,
        thrust_scale=scale_k,
        force_n=force,
        mode=flight.mode.at(grid),
        armed=armed,
        flying=flying,
        alarm_level=level,
        settled=settled,
        true_force_n=truth,
        events=events,
    )


LEVEL_NAMES = {AlarmLevel.NONE: "none", AlarmLevel.WARNING: "warning", AlarmLevel.ALARM: "alarm"}
