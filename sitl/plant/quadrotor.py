"""The simulated quadrotor: one facade over rigid body, motors, inner loop, wind, sensors.

Used by the in-process simulator (stwind_companion.simulation) and by the fake autopilot
(sitl.autopilot / sitl.server). One physics step (1 / ``sim.physics_rate_hz``):

1. inner loop on the true attitude and gyro -> four actuator values;
2. motors: ESC curve, exact first-order lag, saturation (docs/method.md#plant);
3. wind: force over the step from the state at its start (it acts through the centre
   of mass: no wind moment is modelled, M_wind = 0);
4. rigid body: RK4 with thrust and torques held at the trapezoid mean of the rotor
   thrusts at the start and end of the step; ground contact.

Deterministic: the same config, wind (and its seed) and ``seed`` give the same trajectory
bit for bit; the sensor noise has its own generator seeded with ``seed``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.config import SitlConfig
from sitl.plant.inner_loop import InnerLoop
from sitl.plant.motors import Mixer, Motors, ThrustCurve
from sitl.plant.rigid_body import RigidBody
from sitl.plant.sensors import EstimatedState, NoisyEstimator, exact_estimate
from sitl.plant.wind import ConstantForce, ForceWind, WindModel
from stwind_companion import frames

Vec3 = tuple[float, float, float]
_IDLE = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class TruthState:
    """The true state (SI, NED/FRD) at ``time_s``."""

    time_s: float
    position_ned: Vec3
    velocity_ned: Vec3
    acceleration_ned: Vec3
    quaternion: tuple[float, float, float, float]
    roll: float
    pitch: float
    yaw: float
    body_rates: Vec3
    rotor_speeds: tuple[float, float, float, float]
    thrust_n: float
    on_ground: bool


class SimulatedQuadrotor:
    """A quadrotor flying attitude + normalised-throttle targets, as GUIDED_NOGPS would.

    ``on_ground=True`` puts it at rest at z = 0 below the given north/east, disarmed
    (rotors stopped, see :meth:`set_armed`); otherwise it starts hovering at rest at
    ``initial_position_ned``, armed, rotors at hover speed, target = level at
    ``initial_yaw`` with the true hover throttle, so it holds still without input.
    ``wind=None`` is calm air.
    """

    def __init__(
        self,
        config: SitlConfig,
        wind: WindModel | None,
        noise: bool,
        seed: int,
        initial_position_ned=(0.0, 0.0, -2.0),
        initial_yaw: float = 0.0,
        on_ground: bool = False,
    ):
        vehicle, sim = config.vehicle, config.sim
        position = tuple(float(c) for c in initial_position_ned)
        if len(position) != 3 or not all(math.isfinite(c) for c in position) or not math.isfinite(initial_yaw):
            raise ValueError(
                f"initial position must be 3 finite numbers and yaw finite, got {initial_position_ned!r}, {initial_yaw!r}"
            )
        if on_ground:
            position = (position[0], position[1], 0.0)
        elif position[2] >= 0.0:
            raise ValueError(
                f"a vehicle starting in the air needs z < 0 (NED, above the ground), got z = {position[2]}"
            )
        self.dt = 1.0 / sim.physics_rate_hz
        self.wind: WindModel = wind if wind is not None else ForceWind(ConstantForce((0.0, 0.0, 0.0)))
        self.mixer = Mixer(vehicle)
        self.max_thrust_n = self.mixer.max_thrust_n
        self.weight_n = vehicle.weight_n
        self.hover_throttle = self.weight_n / self.max_thrust_n
        q0 = frames.quaternion_from_euler(0.0, 0.0, float(initial_yaw))
        hover_speed = math.sqrt(self.weight_n / (4.0 * vehicle.thrust_coefficient_n_s2))
        self._body = RigidBody(vehicle, position, q0, on_ground=on_ground)
        self._motors = Motors(vehicle, ThrustCurve(sim.thrust_expo), self.dt, 0.0 if on_ground else hover_speed)
        self._loop = InnerLoop(config, self.mixer, self.dt, q0, 0.0 if on_ground else self.hover_throttle)
        self._rotor_inertia = vehicle.rotor_inertia_kg_m2
        self._wrench = self.mixer.wrench(self._motors.thrusts_n)
        self._steps = 0
        self.armed = not on_ground
        self.motor_commands = _IDLE if on_ground else (self._loop.linearization.actuator(self.hover_throttle),) * 4
        self._estimator = (
            NoisyEstimator(sim.noise, sim.physics_rate_hz, sim.telemetry_rate_hz, seed, self._snapshot())
            if noise
            else None
        )

    # --- commands -------------------------------------------------------------------

    def set_attitude_target(self, quaternion_wxyz, throttle: float, body_rates=None) -> None:
        """Target attitude (w, x, y, z body->NED), collective throttle 0..1 of T_max (linear,
        after any angle boost), optional body-rate feed-forward (rad/s, FRD).

        Non-finite values or a zero quaternion raise ValueError; the quaternion is
        normalised and the throttle clamped to [0, 1].
        """
        self._loop.set_target(quaternion_wxyz, throttle, body_rates)

    def set_attitude_target_euler(
        self, roll: float, pitch: float, yaw: float, throttle: float, body_rates=None
    ) -> None:
        """:meth:`set_attitude_target` with ZYX Euler angles (rad)."""
        self.set_attitude_target(frames.quaternion_from_euler(roll, pitch, yaw), throttle, body_rates)

    def set_armed(self, armed: bool) -> None:
        """Motors may spin (armed) or coast to rest (disarmed); the inner loop restarts on arming."""
        armed = bool(armed)
        if armed and not self.armed:
            self._loop.relax(self._body.quaternion)
        self.armed = armed

    def set_thrust_linearization_expo(self, expo: float) -> None:
        """The MOT_THST_EXPO the autopilot linearises with (default: the ESC's true expo)."""
        self._loop.linearization = ThrustCurve(expo)

    # --- time -----------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        return self._steps * self.dt

    def step(self) -> None:
        """One physics step."""
        body, motors, mixer = self._body, self._motors, self.mixer
        if self.armed:
            loop = self._loop
            relaxed = body.on_ground and loop.throttle < self.hover_throttle
            act = loop.update((body.qw, body.qx, body.qy, body.qz), (body.wx, body.wy, body.wz), relaxed)
            motors.step(act)
        else:
            act = _IDLE
            motors.spin_down()
        self.motor_commands = act
        t0, x0, y0, z0 = self._wrench
        wrench = mixer.wrench(motors.thrusts_n)
        t1, x1, y1, z1 = wrench
        force = self.wind.update(
            self._steps * self.dt, self.dt, (body.px, body.py, body.pz), (body.vx, body.vy, body.vz)
        )
        momentum = 0.0
        if self._rotor_inertia:
            w1, w2, w3, w4 = motors.speeds_rad_s
            s1, s2, s3, s4 = mixer.spins
            # A rotor spinning CCW seen from above (s = +1) turns about -z (FRD).
            momentum = -self._rotor_inertia * (s1 * w1 + s2 * w2 + s3 * w3 + s4 * w4)
        body.step(self.dt, 0.5 * (t0 + t1), (0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)), force, momentum)
        self._wrench = wrench
        self._steps += 1
        if self._estimator is not None:
            self._estimator.record(self._steps, self._steps * self.dt, self._snapshot())

    def advance(self, duration_s: float) -> None:
        """Whole physics steps covering ``duration_s`` (rounded to the nearest step)."""
        if not math.isfinite(duration_s) or duration_s < 0.0:
            raise ValueError(f"advance: duration must be finite and >= 0, got {duration_s}")
        step = self.step
        for _ in range(round(duration_s / self.dt)):
            step()

    # --- observation ----------------------------------------------------------------

    def _snapshot(self):
        b = self._body
        return ((b.px, b.py, b.pz), (b.vx, b.vy, b.vz), (b.qw, b.qx, b.qy, b.qz), (b.wx, b.wy, b.wz))

    @property
    def truth(self) -> TruthState:
        b = self._body
        q = b.quaternion
        roll, pitch, yaw = frames.euler_from_quaternion(q)
        return TruthState(
            time_s=self.time_s,
            position_ned=b.position_ned,
            velocity_ned=b.velocity_ned,
            acceleration_ned=b.acceleration_ned,
            quaternion=q,
            roll=roll,
            pitch=pitch,
            yaw=yaw,
            body_rates=b.body_rates,
            rotor_speeds=self._motors.speeds_rad_s,
            thrust_n=self._wrench[0],
            on_ground=b.on_ground,
        )

    def estimate(self) -> EstimatedState:
        """The state estimate now: exact truth with noise off; else the latest noisy sample."""
        if self._estimator is None:
            return exact_estimate(self.time_s, *self._snapshot())
        return self._estimator.latest

    @property
    def wind_force_n(self) -> Vec3:
        """True external (wind) force acting over the last step, N, NED."""
        return self.wind.force_n

    @property
    def on_ground(self) -> bool:
        return self._body.on_ground

    @property
    def touchdown_speed_m_s(self) -> float:
        """Speed at the last touchdown (m/s); 0 before any."""
        return self._body.touchdown_speed_m_s
