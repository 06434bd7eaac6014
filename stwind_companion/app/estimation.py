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
"""

from __future__ import annotations

import math

from stwind_companion.control import ThrustMapping, ThrustScaleEstimator, WindObserver, thrust_acceleration_xy
from stwind_companion.control.types import MAX_GAP_S, MIN_THRUST_COSINE
from stwind_companion.frames import GRAVITY_M_S2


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
