"""The EKF-like state estimate the autopilot would report (SPEC 3, sensors; ``sim.noise``).

With noise on, every telemetry period (``sim.telemetry_rate_hz``) a new estimate is made
from the truth of ``delay_s`` earlier (transport delay, whole physics steps) plus:

- position: white noise (``position_std_m``) and a random-walk bias (GPS wander),
  b <- b + ``position_bias_walk_m_per_sqrt_s`` sqrt(T) N(0, 1) per sample of period T;
- velocity, roll/pitch/yaw, body rates: white noise; the quaternion is rebuilt from the
  noisy Euler angles so both forms agree.

The estimate is held between samples, so reading it more often than the telemetry rate
repeats the latest one, and the noise drawn does not depend on how often it is read.
Its ``time_s`` is the time it was produced (as MAVLink's time_boot_ms is the send time).
With noise off the estimate is the exact truth at the time it is read: no noise, no
delay, no hold. All randomness from one ``numpy.random.Generator`` seeded by the caller.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np

from stwind_companion import frames
from stwind_companion.config import NoiseConfig
from stwind_companion.control.types import VehicleState

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class EstimatedState:
    """What the autopilot reports: NED position/velocity, ZYX Euler, FRD body rates."""

    time_s: float
    position_ned: Vec3
    velocity_ned: Vec3
    roll: float
    pitch: float
    yaw: float
    body_rates: Vec3
    quaternion: tuple[float, float, float, float]

    def to_vehicle_state(self) -> VehicleState:
        """The controller core's input type (stwind_companion.control.types)."""
        return VehicleState(self.time_s, self.position_ned, self.velocity_ned, self.roll, self.pitch, self.yaw, self.body_rates)


def exact_estimate(time_s: float, position_ned, velocity_ned, quaternion, body_rates) -> EstimatedState:
    """The truth in the estimate's form (noise off)."""
    roll, pitch, yaw = frames.euler_from_quaternion(quaternion)
    return EstimatedState(time_s, tuple(position_ned), tuple(velocity_ned), roll, pitch, yaw, tuple(body_rates), tuple(quaternion))


class NoisyEstimator:
    """Delayed, noisy, rate-limited estimate; fed the truth once per physics step."""

    def __init__(self, noise: NoiseConfig, physics_rate_hz: float, telemetry_rate_hz: float, seed: int, initial_truth):
        self.noise = noise
        self._rng = np.random.default_rng(seed)
        self.steps_per_sample = max(1, round(physics_rate_hz / telemetry_rate_hz))
        self.sample_period_s = self.steps_per_sample / physics_rate_hz
        self.delay_steps = round(noise.delay_s * physics_rate_hz)
        # truth snapshots (position, velocity, quaternion, rates); the oldest is the delayed one
        self._history = collections.deque([initial_truth] * (self.delay_steps + 1), maxlen=self.delay_steps + 1)
        self._bias = [0.0, 0.0, 0.0]
        self.latest = self._sample(0.0)

    def record(self, step_index: int, time_s: float, truth) -> None:
        """Push the truth after physics step ``step_index``; produce a sample when one is due."""
        self._history.append(truth)
        if step_index % self.steps_per_sample == 0:
            self.latest = self._sample(time_s)

    def _sample(self, time_s: float) -> EstimatedState:
        nz = self.noise
        n = self._rng.standard_normal(15).tolist()
        position, velocity, quaternion, rates = self._history[0]
        walk = nz.position_bias_walk_m_per_sqrt_s * math.sqrt(self.sample_period_s)
        b = self._bias
        for i in range(3):
            b[i] += walk * n[i]
        p = tuple(position[i] + b[i] + nz.position_std_m * n[3 + i] for i in range(3))
        v = tuple(velocity[i] + nz.velocity_std_m_s * n[6 + i] for i in range(3))
        roll, pitch, yaw = frames.euler_from_quaternion(quaternion)
        sa = nz.attitude_std_rad
        roll, pitch, yaw = roll + sa * n[9], pitch + sa * n[10], frames.wrap_pi(yaw + sa * n[11])
        w = tuple(rates[i] + nz.rate_std_rad_s * n[12 + i] for i in range(3))
        q = frames.quaternion_from_euler(roll, pitch, yaw)
        return EstimatedState(time_s, p, v, roll, pitch, yaw, w, q)  # type: ignore[arg-type]

    @property
    def position_bias_m(self) -> Vec3:
        return tuple(self._bias)  # type: ignore[return-value]
