"""The app's always-live estimates: wind force for the alarm, thrust scale for the wire.

See docs/method.md#wind-alarm and docs/method.md#thrust-mapping.
The wind alarm must work whichever controller flies (``sta``
and ``pid`` have no observer) and in every state, also while the autopilot flies
(take-off, LAND, a pilot's LOITER). So the app runs its own
:class:`~stwind_companion.control.observer.WindObserver` on each accepted sample with
the thrust actually applied:

- while the companion commands: the thrust its last setpoint produces, through the
  thrust mapping with the learned scale (the same known input as the controller's own
  observer);
- otherwise: the thrust the vertical dynamics show, m (g - a_z) / (cos phi cos theta),
  with a_z from consecutive velocity samples (the autopilot holds altitude, so this is
  close to its thrust without knowing its throttle).

:class:`ThrustScale` learns the ratio produced / requested thrust (a stale
MOT_THST_HOVER) online with :class:`~stwind_companion.control.thrust.ThrustScaleEstimator`
and writes it into the mapping, so the wire value, and with it the force estimate, is
right to a few per cent.

:class:`FlownEstimates` feeds both on each sample, with the thrust flown over the step
that just ended: the last setpoint's when the ATTITUDE_TARGET echo confirms it is flown,
else the echo's own throttle, else none (the vertical dynamics above).
"""

from __future__ import annotations

import math

from stwind_companion.control import ThrustMapping, ThrustScaleEstimator, WindObserver, thrust_acceleration_xy
from stwind_companion.control.types import MAX_GAP_S, MIN_THRUST_COSINE
from stwind_companion.frames import GRAVITY_M_S2, euler_from_quaternion, tilt_angle

ECHO_MAX_AGE_S = 0.25
"""An ATTITUDE_TARGET older than this (vehicle time) says nothing about the thrust now."""

ECHO_MATCH = 0.05
"""Normalized thrust: an echo further than this from our setpoint means it is not flown."""


class WindMonitor:
    """Horizontal wind-force estimate (N, NED) from telemetry and the applied thrust."""

    def __init__(self, config):
        self.mass_kg = config.vehicle.mass_kg
        self.observer = WindObserver.from_config(config)
        self._vz_prev: float | None = None

    def reset(self) -> None:
        self.observer.reset()
        self._vz_prev = None

    @property
    def force_n(self) -> tuple[float, float]:
        return self.observer.wind_force_estimate_n

    def update(self, state, dt_s: float | None, applied_thrust_n: float | None) -> tuple[float, float]:
        """One sample; ``applied_thrust_n`` None means: infer it from the vertical dynamics."""
        vz = state.velocity_ned[2]
        vz_prev, self._vz_prev = self._vz_prev, vz
        if dt_s is None or not 0.0 < dt_s <= MAX_GAP_S:
            # restart the differentiator over the gap, keeping the wind it had estimated
            self.observer.reset(self.observer.disturbance_accel_m_s2)
            dt_s = 0.0  # initialises the observer on this sample
        if applied_thrust_n is None:
            a_z = (vz - vz_prev) / dt_s if (vz_prev is not None and dt_s > 0.0) else 0.0
            cc = max(MIN_THRUST_COSINE, math.cos(state.roll) * math.cos(state.pitch))
            applied_thrust_n = self.mass_kg * (GRAVITY_M_S2 - a_z) / cc
        a_thr = thrust_acceleration_xy(applied_thrust_n, self.mass_kg, state.roll, state.pitch, state.yaw)
        self.observer.update(state.velocity_ned[:2], a_thr, dt_s)
        return self.force_n


class ThrustScale:
    """The thrust mapping on the wire plus its online scale estimate (docs/method.md#thrust-mapping)."""

    def __init__(self, config, hover_throttle: float):
        self.mapping = ThrustMapping.from_hover_throttle(config.vehicle.mass_kg, hover_throttle)
        self.estimator = ThrustScaleEstimator.from_config(config)

    @property
    def scale(self) -> float:
        return self.mapping.scale

    def update(self, state, dt_s: float | None, requested_unscaled_n: float | None) -> float:
        """One sample; ``requested_unscaled_n`` is the last setpoint's thrust under the
        reported hover throttle alone, None when the companion was not commanding."""
        dt = dt_s if dt_s is not None and 0.0 < dt_s <= MAX_GAP_S else 0.0
        self.mapping.scale = self.estimator.update(
            state.velocity_ned[2], requested_unscaled_n, state.roll, state.pitch, dt
        )
        return self.mapping.scale


class FlownEstimates:
    """Per accepted sample: the thrust the vehicle flew over the step that just ended, and the
    wind force and thrust scale estimated on it (the supervisor's, in every armed state)."""

    def __init__(self, decoder, encoder, thrust: ThrustScale, monitor: WindMonitor):
        self.decoder = decoder
        self.encoder = encoder
        self.thrust = thrust
        self.monitor = monitor
        self.flown_thrust_n: float | None = None
        """Thrust (N) flown over the last step; None when not known (or disarmed)."""

    def update(self, state, dt_s: float | None, armed: bool, airborne: bool, last_setpoint) -> tuple[float, float]:
        """One sample; ``last_setpoint`` is the one sent on the previous sample (or None).
        The thrust scale learns only ``airborne``. Returns the wind force (N, NED)."""
        applied = None
        if armed:
            unscaled = self._flown_unscaled_n(state, last_setpoint)
            applied = unscaled * self.thrust.scale if unscaled is not None else None
            force = self.monitor.update(state, dt_s, applied)
            self.thrust.update(state, dt_s, unscaled if airborne else None)
        else:
            self.monitor.reset()
            force = (0.0, 0.0)
        self.flown_thrust_n = applied
        return force

    def _flown_unscaled_n(self, state, last_sp) -> float | None:
        """Thrust (N, under the reported hover throttle) the autopilot flew over the last step.

        Our own setpoint when the ATTITUDE_TARGET echo confirms it is being flown (or no
        echo is fresh); otherwise the echo's throttle_in through the same mapping (the
        autopilot flying itself: take-off, LAND, a mode change not yet in a heartbeat);
        None when neither is known.
        """
        echo = self.decoder.attitude_target
        fresh = echo is not None and abs(echo.time_boot_ms * 1e-3 - state.time_s) <= ECHO_MAX_AGE_S
        if last_sp is not None and (not fresh or abs(echo.thrust - last_sp.thrust_normalized) <= ECHO_MATCH):
            return self.encoder.unscaled_thrust_n(last_sp)
        if not fresh or not math.isfinite(echo.thrust):
            return None
        tilt = tilt_angle(*euler_from_quaternion(echo.q)[:2])
        return self.thrust.mapping.from_normalized(echo.thrust, tilt) / self.thrust.scale

    def vehicle_effort(self, state, mass_kg: float) -> tuple[float, tuple[float, float]]:
        """The thrust (N) the vehicle is flying and the wind already estimated (m/s^2):
        where the controller must start so that its first command changes nothing."""
        thrust = self.flown_thrust_n
        if thrust is None or not math.isfinite(thrust):
            cc = max(MIN_THRUST_COSINE, math.cos(state.roll) * math.cos(state.pitch))
            thrust = mass_kg * GRAVITY_M_S2 / cc
        return thrust, self.monitor.observer.disturbance_accel_m_s2
