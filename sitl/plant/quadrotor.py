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

The step is one kernel (:func:`physics_steps`, compiled with numba when installed, see
:mod:`sitl.plant.jit`) over the components' state vectors. :meth:`SimulatedQuadrotor.advance`
runs all its steps in one call when the wind is a force profile of time alone
(:class:`~sitl.plant.wind.ForceWind`: its forces are known in advance) or an air-velocity
wind (:class:`~sitl.plant.wind.AirVelocityWind`: its step is a kernel too, run inside
:func:`air_wind_physics_steps` on the wind's own state vectors); any other wind depends
on the vehicle's state through Python, so it is stepped one physics step per call. A
profile fixed for the whole flight is evaluated FORCE_CHUNK_STEPS steps ahead at a time
(:func:`~sitl.plant.force_profiles.fixed_for_the_flight`): one vectorised call per second of flight
instead of one Python call per step, the largest cost around the compiled kernel.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sitl.config import SitlConfig
from sitl.plant import rigid_body as rb
from sitl.plant.attitude_laws import THROTTLE, euler_from_quaternion
from sitl.plant.force_profiles import ConstantForce, fixed_for_the_flight
from sitl.plant.inner_loop import InnerLoop, inner_loop_update
from sitl.plant.jit import COMPILED, floats, kernel, state_vector
from sitl.plant.motors import KF, Mixer, Motors, ThrustCurve, mixer_wrench, motors_spin_down, motors_step
from sitl.plant.rigid_body import RigidBody, rigid_body_step
from sitl.plant.sensors import SNAPSHOT_SIZE, EstimatedState, NoisyEstimator, exact_estimate
from sitl.plant.wind import AirVelocityWind, ForceWind, WindModel, air_wind_step
from stwind_companion import frames

Vec3 = tuple[float, float, float]
_IDLE = (0.0, 0.0, 0.0, 0.0)

# The quadrotor's own state vector: the wrench (T, tau_x, tau_y, tau_z) of the rotors'
# thrusts at the end of the last step, the last motor commands, and the position and
# velocity at the start of the last step (what the wind saw).
WRENCH, COMMANDS, START_POSITION, START_VELOCITY = 0, 4, 8, 11
STATE_SIZE = 14
# Its parameters: dt, hover throttle, rotor inertia (kg m^2), the rotors' spins.
DT, HOVER_THROTTLE, ROTOR_INERTIA, SPINS = 0, 1, 2, 3
FORCE_CHUNK_STEPS = 400
"""Physics steps of a fixed force profile evaluated at once (1 s at 400 Hz)."""
SNAPSHOT = SNAPSHOT_SIZE
"""Per step :func:`physics_steps` can record the body's first SNAPSHOT state entries:
position, velocity, quaternion, rates (the estimator's snapshot)."""


@kernel
def physics_step(q, qp, body, body_p, rotors, rotors_p, mixer, loop, loop_p, armed, fx, fy, fz) -> None:
    """One physics step (see the module docstring) with the wind force (fx, fy, fz), N, NED."""
    dt = qp[DT]
    q[START_POSITION], q[START_POSITION + 1], q[START_POSITION + 2] = body[rb.PX], body[rb.PY], body[rb.PZ]
    q[START_VELOCITY], q[START_VELOCITY + 1], q[START_VELOCITY + 2] = body[rb.VX], body[rb.VY], body[rb.VZ]
    if armed:
        relaxed = body[rb.ON_GROUND] != 0.0 and loop[THROTTLE] < qp[HOVER_THROTTLE]
        a1, a2, a3, a4 = inner_loop_update(
            loop,
            loop_p,
            mixer,
            (body[rb.QW], body[rb.QX], body[rb.QY], body[rb.QZ]),
            (body[rb.WX], body[rb.WY], body[rb.WZ]),
            relaxed,
        )
        motors_step(rotors, rotors_p, a1, a2, a3, a4)
    else:
        a1 = a2 = a3 = a4 = 0.0
        motors_spin_down(rotors, rotors_p)
    q[COMMANDS], q[COMMANDS + 1], q[COMMANDS + 2], q[COMMANDS + 3] = a1, a2, a3, a4
    kf = rotors_p[KF]
    w1, w2, w3, w4 = rotors[0], rotors[1], rotors[2], rotors[3]
    t1, x1, y1, z1 = mixer_wrench(mixer, kf * w1 * w1, kf * w2 * w2, kf * w3 * w3, kf * w4 * w4)
    momentum = 0.0
    inertia = qp[ROTOR_INERTIA]
    if inertia != 0.0:
        # A rotor spinning CCW seen from above (s = +1) turns about -z (FRD).
        s1, s2, s3, s4 = qp[SPINS], qp[SPINS + 1], qp[SPINS + 2], qp[SPINS + 3]
        momentum = -inertia * (s1 * w1 + s2 * w2 + s3 * w3 + s4 * w4)
    rigid_body_step(
        body,
        body_p,
        dt,
        0.5 * (q[WRENCH] + t1),
        0.5 * (q[WRENCH + 1] + x1),
        0.5 * (q[WRENCH + 2] + y1),
        0.5 * (q[WRENCH + 3] + z1),
        fx,
        fy,
        fz,
        momentum,
    )
    q[WRENCH], q[WRENCH + 1], q[WRENCH + 2], q[WRENCH + 3] = t1, x1, y1, z1


@kernel
def physics_steps(q, qp, body, body_p, rotors, rotors_p, mixer, loop, loop_p, armed, forces, trace) -> None:
    """len(forces) / 3 physics steps, the wind force (N, NED) of step i at
    forces[3 i: 3 i + 3]; the body's state after each step into ``trace`` if it is not
    empty (SNAPSHOT values per step)."""
    for i in range(len(forces) // 3):
        physics_step(
            q,
            qp,
            body,
            body_p,
            rotors,
            rotors_p,
            mixer,
            loop,
            loop_p,
            armed,
            forces[3 * i],
            forces[3 * i + 1],
            forces[3 * i + 2],
        )
        if len(trace) > 0:
            for j in range(SNAPSHOT):
                trace[SNAPSHOT * i + j] = body[j]


@kernel
def air_wind_physics_steps(
    q, qp, body, body_p, rotors, rotors_p, mixer, loop, loop_p, armed, steps, a, ap, d, dp, noise, trace
) -> None:
    """``steps`` physics steps in an air-velocity wind (:func:`~sitl.plant.wind.air_wind_step`
    on its vectors ``a`` .. ``noise``, from the state at each step's start); ``trace`` as
    :func:`physics_steps`."""
    dt = qp[DT]
    for i in range(steps):
        fx, fy, fz = air_wind_step(a, ap, d, dp, noise, dt, -body[rb.PZ], body[rb.VX], body[rb.VY], body[rb.VZ])
        physics_step(q, qp, body, body_p, rotors, rotors_p, mixer, loop, loop_p, armed, fx, fy, fz)
        if len(trace) > 0:
            for j in range(SNAPSHOT):
                trace[SNAPSHOT * i + j] = body[j]


class TruthState(NamedTuple):
    """The true state (SI, NED/FRD) at ``time_s`` (a named tuple: made every controller cycle)."""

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
        commands = _IDLE if on_ground else (self._loop.linearization.actuator(self.hover_throttle),) * 4
        self._state = state_vector([*self.mixer.wrench(self._motors.thrusts_n), *commands, *position, 0.0, 0.0, 0.0])
        self._params = state_vector([self.dt, self.hover_throttle, vehicle.rotor_inertia_kg_m2, *self.mixer.spins])
        self._steps = 0
        self.armed = not on_ground
        # the kernel takes the wind's forces in advance only from a profile of time alone
        self._force_profile = self.wind.profile if isinstance(self.wind, ForceWind) else None
        self._fixed_profile = self._force_profile is not None and fixed_for_the_flight(self._force_profile)
        # an air-velocity wind steps inside the kernel; other winds in Python, step by step
        self._air_wind = self.wind if isinstance(self.wind, AirVelocityWind) else None
        self._force_chunk: tuple[int, object] = (0, [])  # (its first step, 3 forces per step)
        self._no_trace = state_vector(())
        self._trace_buffer = self._no_trace
        self._step_force = state_vector((0.0, 0.0, 0.0))
        body, rotors, loop = self._body, self._motors, self._loop
        # what physics_steps takes first, the same vectors for the vehicle's life
        self._components = (
            self._state,
            self._params,
            body.state,
            body.params,
            rotors.speeds,
            rotors.params,
            self.mixer.params,
            loop.state,
            loop.params,
        )
        self._observation_step = -1
        self._observation: tuple = ((), (0.0, 0.0, 0.0))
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

    @property
    def motor_commands(self) -> tuple[float, float, float, float]:
        """The actuator values (0..1) of the last step."""
        return floats(self._state, COMMANDS, COMMANDS + 4)

    def step(self) -> None:
        """One physics step."""
        self._run(1)

    def advance(self, duration_s: float) -> None:
        """Whole physics steps covering ``duration_s`` (rounded to the nearest step)."""
        if not math.isfinite(duration_s) or duration_s < 0.0:
            raise ValueError(f"advance: duration must be finite and >= 0, got {duration_s}")
        steps = round(duration_s / self.dt)
        if self._force_profile is not None or self._air_wind is not None:
            self._run(steps)
        else:
            for _ in range(steps):
                self._run(1)

    def _run(self, steps: int) -> None:
        """``steps`` physics steps in one kernel call; for more than one the wind must be a
        force profile (its forces known ahead) or an air-velocity wind (stepped in the kernel)."""
        if steps == 0:
            return
        dt, first, wind = self.dt, self._steps, self.wind
        estimator = self._estimator
        trace = self._trace(steps) if estimator is not None else self._no_trace
        if self._air_wind is not None:
            air_wind_physics_steps(*self._components, self.armed, steps, *self._air_wind.kernel_vectors(steps), trace)
        else:
            if steps == 1:  # a wind of the vehicle's state in Python (the SIM_WIND_* parameter wind)
                start = floats(self._body.state, rb.PX, rb.QW)
                forces = self._step_force
                forces[0], forces[1], forces[2] = wind.update(first * dt, dt, start[0:3], start[3:6])
            elif self._fixed_profile:
                forces = self._forces_ahead(first, steps)
            else:
                force_n = self._force_profile.force_n
                forces = state_vector([c for k in range(steps) for c in force_n((first + k) * dt)])
            physics_steps(*self._components, self.armed, forces, trace)
            if steps > 1:  # the wind's own record of the last step, as stepping it would leave it
                start = floats(self._state, START_POSITION, STATE_SIZE)
                wind.update((first + steps - 1) * dt, dt, start[0:3], start[3:6])
        self._steps = first + steps
        if estimator is not None:
            estimator.record_steps(first + 1, dt, trace.tolist() if COMPILED else trace)

    def _trace(self, steps: int):
        """A vector for ``steps`` snapshots, reused while the count stays the same (the
        estimator copies what it needs out of it at once)."""
        if len(self._trace_buffer) != SNAPSHOT * steps:
            self._trace_buffer = state_vector([0.0] * (SNAPSHOT * steps))
        return self._trace_buffer

    def _forces_ahead(self, first: int, steps: int):
        """The fixed profile's forces of steps ``first`` .. ``first + steps - 1``, flat, from
        the chunk evaluated ahead (a new chunk where it does not cover them)."""
        start, chunk = self._force_chunk
        if first < start or 3 * (first + steps - start) > len(chunk):
            start = first
            times = (first + np.arange(max(steps, FORCE_CHUNK_STEPS))) * self.dt
            flat = self._force_profile.forces_n(times).ravel()
            chunk = flat if COMPILED else flat.tolist()
            self._force_chunk = (start, chunk)
        return chunk[3 * (first - start) : 3 * (first - start + steps)]

    # --- observation ----------------------------------------------------------------

    def _observed(self) -> tuple[tuple, tuple[float, float, float]]:
        """The body's state vector as floats and its ZYX Euler angles, once per step."""
        if self._observation_step != self._steps:
            v = floats(self._body.state, 0, rb.STATE_SIZE)
            self._observation = (v, euler_from_quaternion(v[rb.QW : rb.WX]))
            self._observation_step = self._steps
        return self._observation

    def _snapshot(self):
        v = floats(self._body.state, 0, SNAPSHOT)
        return (v[0:3], v[3:6], v[6:10], v[10:13])

    @property
    def truth(self) -> TruthState:
        v, (roll, pitch, yaw) = self._observed()
        return TruthState(
            self.time_s,
            v[rb.PX : rb.VX],
            v[rb.VX : rb.QW],
            rb.acceleration_ned(v),
            v[rb.QW : rb.WX],
            roll,
            pitch,
            yaw,
            v[rb.WX : rb.ON_GROUND],
            self._motors.speeds_rad_s,
            float(self._state[WRENCH]),
            bool(v[rb.ON_GROUND]),
        )

    def estimate(self) -> EstimatedState:
        """The state estimate now: exact truth with noise off; else the latest noisy sample."""
        if self._estimator is None:
            v, euler = self._observed()
            return exact_estimate(self.time_s, v[0:3], v[3:6], v[6:10], v[10:13], euler)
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
