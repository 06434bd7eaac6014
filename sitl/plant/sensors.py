"""The EKF-like state estimate the autopilot would report (docs/method.md#plant; ``sim.noise``).

The error model is the one measured on the real ArduCopter 4.7-dev SITL (EKF3 on SITL's
noise-free 5 Hz GPS with 100 ms lag, 3 kg "+" frame): LOCAL_POSITION_NED against the
simulator's true state (dataflash SIM2, 400 Hz), hover and circle flights, calm and in
wind. With noise on, every telemetry period (``sim.telemetry_rate_hz``) a new estimate is
made from the truth of whole physics steps earlier:

- position: truth ``position_delay_s`` old (measured 30 ms) + a Gauss-Markov wander
  (``position_wander_std_m``, correlation time ``position_wander_time_s``; measured
  4-9 mm per axis, autocorrelation 0.8 at 0.5 s), the discrete exact step
  x <- a x + sigma sqrt(1 - a^2) N(0, 1), a = exp(-T / tau) per sample of period T;
  + a random-walk bias b <- b + ``position_bias_walk_m_per_sqrt_s`` sqrt(T) N(0, 1);
  + white noise ``position_std_m``;
- velocity: truth ``velocity_delay_s`` old (measured: residual smallest at 0-20 ms),
  less ``VELOCITY_ACCEL_LAG_S`` x the acceleration low-passed over
  ``VELOCITY_LAG_FILTER_S`` (measured: -45 ms x the acceleration on the circle; it is
  what makes the companion's circle error on the real firmware ~1 cm slow wander, not
  cycle-to-cycle noise), turned about the vertical by ``velocity_heading_error_deg``
  (measured -0.75 deg: the error has a +-1.3 % cross term in the other axis), plus the
  constant ``velocity_bias_ned_m_s`` (measured -2.0 / +1.8 cm/s N/E in every flight,
  hover included, while the reported position does not drift: the EKF's velocity and
  position states disagree) and white noise ``velocity_std_m_s``;
- roll/pitch/yaw and body rates: truth ``attitude_delay_s`` old + white noise; the
  quaternion is rebuilt from the noisy Euler angles so both forms agree.

LOCAL_POSITION_NED and ATTITUDE are float32 on the wire (steps of 1e-6 m measured, no
quantisation to model). The estimate is held between samples, so reading it more often
than the telemetry rate repeats the latest one, and the noise drawn does not depend on
how often it is read. Its ``time_s`` is the time it was produced (as MAVLink's
time_boot_ms is the send time). With noise off the estimate is the exact truth at the
time it is read: no noise, no delay, no hold. All randomness from one
``numpy.random.Generator`` seeded by the caller.
"""

from __future__ import annotations

import collections
import math
from typing import NamedTuple

import numpy as np

from sitl.config import NoiseConfig
from stwind_companion import frames
from stwind_companion.control.types import VehicleState

Vec3 = tuple[float, float, float]
VELOCITY_ACCEL_LAG_S = 0.04
"""The EKF's velocity error is -this x the (low-passed) acceleration: measured on the real
SITL's circle flights, -45 ms x the acceleration in LOCAL_POSITION_NED against SIM2, a
30-40 ms best lag of EKF3's XKF1 velocity against SIM2 (data/arducopter-sitl/w5)."""
VELOCITY_LAG_FILTER_S = 0.46
"""... through a first-order filter of EKF3's GPS correction time (a 1 m GPS offset is
fused with this time constant, :mod:`sitl.autopilot.ekf`): the lag is the GPS fusion's,
the IMU prediction between fixes is not delayed. (A plain 40 ms delay of the whole
velocity would also delay its fast part, which the companion's loop does not see on the
real one: it oscillates with it.)"""
_DRAWS = 18  # normals per sample: bias walk, wander, white position, velocity, attitude, rates (3 each)


class EstimatedState(NamedTuple):
    """What the autopilot reports: NED position/velocity, ZYX Euler, FRD body rates (a named
    tuple: made every controller cycle)."""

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
        return VehicleState(
            self.time_s, self.position_ned, self.velocity_ned, self.roll, self.pitch, self.yaw, self.body_rates
        )


def exact_estimate(time_s: float, position_ned, velocity_ned, quaternion, body_rates, euler=None) -> EstimatedState:
    """The truth in the estimate's form (noise off); ``euler``: the quaternion's (roll, pitch,
    yaw) if already known."""
    roll, pitch, yaw = frames.euler_from_quaternion(quaternion) if euler is None else euler
    return EstimatedState(
        time_s, tuple(position_ned), tuple(velocity_ned), roll, pitch, yaw, tuple(body_rates), tuple(quaternion)
    )


SNAPSHOT_SIZE = 13
"""A truth snapshot, flat: position (3), velocity (3), quaternion (4), body rates (3)."""


def _flat(truth) -> tuple:
    position, velocity, quaternion, rates = truth
    return (*position, *velocity, *quaternion, *rates)


class NoisyEstimator:
    """Delayed, noisy, rate-limited estimate; fed the truth once per physics step
    (:meth:`record`) or a run of steps at once (:meth:`record_steps`)."""

    def __init__(self, noise: NoiseConfig, physics_rate_hz: float, telemetry_rate_hz: float, seed: int, initial_truth):
        self.noise = noise
        self._rng = np.random.default_rng(seed)
        self.steps_per_sample = max(1, round(physics_rate_hz / telemetry_rate_hz))
        self.sample_period_s = self.steps_per_sample / physics_rate_hz
        self.position_delay_steps = round(noise.position_delay_s * physics_rate_hz)
        self.velocity_delay_steps = round(noise.velocity_delay_s * physics_rate_hz)
        self.attitude_delay_steps = round(noise.attitude_delay_s * physics_rate_hz)
        depth = 1 + max(self.position_delay_steps, self.velocity_delay_steps, self.attitude_delay_steps)
        # flat truth snapshots (SNAPSHOT_SIZE values); [-1] is the newest
        self._history = collections.deque([_flat(initial_truth)] * depth, maxlen=depth)
        self._wander_a = math.exp(-self.sample_period_s / noise.position_wander_time_s)
        self._wander_k = noise.position_wander_std_m * math.sqrt(1.0 - self._wander_a**2)
        self._walk = noise.position_bias_walk_m_per_sqrt_s * math.sqrt(self.sample_period_s)
        heading = math.radians(noise.velocity_heading_error_deg)
        self._cos_h, self._sin_h = math.cos(heading), math.sin(heading)
        self._bias = [0.0, 0.0, 0.0]
        self._accel_k = 1.0 - math.exp(-self.sample_period_s / VELOCITY_LAG_FILTER_S)
        self._accel = [0.0, 0.0, 0.0]
        self._v_prev = tuple(initial_truth[1])
        # the wander starts in its stationary distribution: no settling transient
        self._wander = (noise.position_wander_std_m * self._rng.standard_normal(3)).tolist()
        self.latest = self._sample(0.0)

    def record(self, step_index: int, time_s: float, truth) -> None:
        """Push the truth (position, velocity, quaternion, rates) after physics step
        ``step_index``; produce a sample when one is due."""
        self._history.append(_flat(truth))
        if step_index % self.steps_per_sample == 0:
            self.latest = self._sample(time_s)

    def record_steps(self, first_step: int, dt: float, values) -> None:
        """:meth:`record` for the steps from ``first_step`` on, their truths given flat
        (SNAPSHOT_SIZE values each, as the plant's kernel traces them): one call per
        controller cycle instead of one per physics step."""
        history, every = self._history, self.steps_per_sample
        for k in range(len(values) // SNAPSHOT_SIZE):
            history.append(values[SNAPSHOT_SIZE * k : SNAPSHOT_SIZE * (k + 1)])
            step = first_step + k
            if step % every == 0:
                self.latest = self._sample(step * dt)

    def _sample(self, time_s: float) -> EstimatedState:
        nz, h = self.noise, self._history
        n = self._rng.standard_normal(_DRAWS).tolist()
        position = h[-1 - self.position_delay_steps][0:3]
        velocity = h[-1 - self.velocity_delay_steps][3:6]
        attitude = h[-1 - self.attitude_delay_steps]
        quaternion, rates = attitude[6:10], attitude[10:13]
        # written out per axis (no generators): this runs for every sample of a noisy run
        b, x, a, k = self._bias, self._wander, self._wander_a, self._wander_k
        for i in range(3):
            b[i] += self._walk * n[i]
            x[i] = a * x[i] + k * n[3 + i]
        sp = nz.position_std_m
        p = (
            position[0] + b[0] + x[0] + sp * n[6],
            position[1] + b[1] + x[1] + sp * n[7],
            position[2] + b[2] + x[2] + sp * n[8],
        )
        acc, v_prev, ka = self._accel, self._v_prev, self._accel_k
        for i in range(3):
            acc[i] += ka * ((velocity[i] - v_prev[i]) / self.sample_period_s - acc[i])
        self._v_prev = tuple(velocity)
        lag = VELOCITY_ACCEL_LAG_S
        vx, vy, vz = velocity[0] - lag * acc[0], velocity[1] - lag * acc[1], velocity[2] - lag * acc[2]
        vb = nz.velocity_bias_ned_m_s
        sv = nz.velocity_std_m_s
        v = (
            self._cos_h * vx - self._sin_h * vy + vb[0] + sv * n[9],
            self._sin_h * vx + self._cos_h * vy + vb[1] + sv * n[10],
            vz + vb[2] + sv * n[11],
        )
        roll, pitch, yaw = frames.euler_from_quaternion(quaternion)
        sa = nz.attitude_std_rad
        roll, pitch, yaw = roll + sa * n[12], pitch + sa * n[13], frames.wrap_pi(yaw + sa * n[14])
        sw = nz.rate_std_rad_s
        w = (rates[0] + sw * n[15], rates[1] + sw * n[16], rates[2] + sw * n[17])
        q = frames.quaternion_from_euler(roll, pitch, yaw)
        return EstimatedState(time_s, p, v, roll, pitch, yaw, w, q)  # type: ignore[arg-type]

    @property
    def position_bias_m(self) -> Vec3:
        """The random-walk part of the position error."""
        return tuple(self._bias)  # type: ignore[return-value]

    @property
    def position_wander_m(self) -> Vec3:
        """The Gauss-Markov part of the position error."""
        return tuple(self._wander)  # type: ignore[return-value]
