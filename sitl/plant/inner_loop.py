"""The autopilot's inner loop in the simulator: attitude target + throttle -> motors (docs/method.md#plant).

Two attitude controllers with one signature, ``torque(state, params, q_body, gyro) ->
(tau_x, tau_y, tau_z)`` (N m, FRD), chosen by ``sim.inner_loop``:

- ``ardupilot`` (:func:`~sitl.plant.attitude_laws.ardupilot_torque`): ArduCopter's AC_AttitudeControl
  (docs/arducopter.md#attitude-and-position-controllers): input shaping of the target with ATC_INPUT_TC and the
  acceleration limits, angle P through ``sqrt_controller``, body-rate feed-forward, then
  AC_PID rate loops on the gyro whose outputs, normalised to [-1, 1], are scaled to the
  vehicle's full differential authority (:attr:`Mixer.max_torque_n_m`).
- ``paper-sta`` (:func:`~sitl.plant.attitude_laws.paper_sta_torque`): the paper's super-twisting
  attitude laws (eqs. 30 and 37, gains Table II).

:class:`InnerLoop` holds the target (as GUIDED's ``input_quaternion`` does), runs the
chosen controller every physics step (ArduCopter's 400 Hz loop), mixes with roll/pitch
priority and linearises the thrust with ``apply_thrust_curve`` so a normalised collective
throttle t yields t * T_max (docs/method.md#thrust-mapping). Angle boost is the autopilot's business: the
throttle given here is the final, boosted value.

The loop's state (target, shaped target, rate-loop filters and integrators, the mixer's
last limits) is one state vector and its constants one parameter vector, stepped by
kernels (:mod:`sitl.plant.jit`), so the quadrotor's compiled physics step runs it too.
"""

from __future__ import annotations

import math

from sitl.config import ArduAttitudeGains, PaperAttitudeGains, SitlConfig
from sitl.plant.attitude_laws import (
    ANGLE_P,
    ARDUPILOT,
    CTRL_ACC,
    DESIRED_Q,
    DESIRED_RATES,
    DT,
    EPS,
    INERTIA,
    INPUT_P,
    K1,
    K2,
    KIND,
    LAMBDA,
    LIMITS,
    LINEARIZATION,
    MAX_THRUST,
    MAX_TORQUE,
    MOTOR_THRUST_MAX,
    PAPER_STA,
    PARAMS_SIZE,
    PID,
    PID_GAIN_SIZE,
    PID_GAINS,
    PID_STATE,
    RATE_MAX,
    RP_CONTROLLER_ACCEL_MAX,
    RP_CONTROLLER_ACCEL_MIN,
    SHAPE_ACC,
    STA_INTEGRAL,
    STATE_SIZE,
    TARGET_Q,
    TARGET_RATES,
    THROTTLE,
    Y_CONTROLLER_ACCEL_MAX,
    Y_CONTROLLER_ACCEL_MIN,
    ardupilot_torque,
    clamp,
    filter_alpha,
    normalized,
    paper_sta_torque,
    quaternion_at,
    quaternion_from_rotation_vector,
    quaternion_multiply,
)
from sitl.plant.jit import floats, kernel, state_vector
from sitl.plant.motors import Mixer, MixerLimits, ThrustCurve, mixer_motor_thrusts, thrust_actuator

_NO_RATES = (0.0, 0.0, 0.0)


@kernel
def relax(s, q_body) -> None:
    """Relax onto the current attitude (ArduCopter's ``relax_attitude_controllers``): the
    shaped target is the body's attitude at rest, the rate loops and integrals restart."""
    s[TARGET_Q], s[TARGET_Q + 1], s[TARGET_Q + 2], s[TARGET_Q + 3] = q_body
    for i in range(3):
        s[TARGET_RATES + i] = 0.0
        k = PID + PID_STATE * i
        s[k] = s[k + 1] = s[k + 2] = s[k + 3] = 0.0
        s[k + 4] = 1.0
        s[STA_INTEGRAL + i] = 0.0
    for i in range(4):
        s[LIMITS + i] = 0.0


@kernel
def inner_loop_update(s, p, mixer, q_body, gyro, relaxed: bool) -> tuple[float, float, float, float]:
    """One step of :class:`InnerLoop` on its state ``s``, parameters ``p`` and the mixer's ``mixer``."""
    thrust = s[THROTTLE] * p[MAX_THRUST]
    if relaxed:
        relax(s, q_body)
        tx, ty, tz = 0.0, 0.0, 0.0
    elif p[KIND] == ARDUPILOT:
        tx, ty, tz = ardupilot_torque(s, p, q_body, gyro)
    else:
        tx, ty, tz = paper_sta_torque(s, p, q_body, gyro)
    r0, r1, r2 = s[DESIRED_RATES], s[DESIRED_RATES + 1], s[DESIRED_RATES + 2]
    if r0 != 0.0 or r1 != 0.0 or r2 != 0.0:
        dt = p[DT]
        dq = quaternion_from_rotation_vector((r0 * dt, r1 * dt, r2 * dt))
        q = normalized(quaternion_multiply(quaternion_at(s, DESIRED_Q), dq))
        s[DESIRED_Q], s[DESIRED_Q + 1], s[DESIRED_Q + 2], s[DESIRED_Q + 3] = q
    f1, f2, f3, f4, l0, l1, l2, l3 = mixer_motor_thrusts(mixer, thrust, tx, ty, tz)
    s[LIMITS], s[LIMITS + 1], s[LIMITS + 2], s[LIMITS + 3] = l0, l1, l2, l3
    inv = 1.0 / p[MOTOR_THRUST_MAX]
    e1, e2, e4 = p[LINEARIZATION], p[LINEARIZATION + 1], p[LINEARIZATION + 2]
    return (
        thrust_actuator(f1 * inv, e1, e2, e4),
        thrust_actuator(f2 * inv, e1, e2, e4),
        thrust_actuator(f3 * inv, e1, e2, e4),
        thrust_actuator(f4 * inv, e1, e2, e4),
    )


def _ardupilot_params(p: list, gains: ArduAttitudeGains, max_torque_n_m: tuple[float, float, float], dt: float):
    p[INPUT_P] = 1.0 / max(gains.input_tc_s, 0.01)
    rp_acc = math.radians(gains.accel_max_deg_s2)
    y_acc = math.radians(gains.yaw_accel_max_deg_s2)
    p[SHAPE_ACC : SHAPE_ACC + 3] = (rp_acc, rp_acc, y_acc)
    p[ANGLE_P : ANGLE_P + 3] = (gains.angle_p, gains.angle_p, gains.yaw_angle_p)
    rp_ctrl = clamp(0.5 * rp_acc, RP_CONTROLLER_ACCEL_MIN, RP_CONTROLLER_ACCEL_MAX)
    y_ctrl = clamp(0.5 * y_acc, Y_CONTROLLER_ACCEL_MIN, Y_CONTROLLER_ACCEL_MAX)
    p[CTRL_ACC : CTRL_ACC + 3] = (rp_ctrl, rp_ctrl, y_ctrl)
    p[RATE_MAX] = math.radians(gains.rate_max_deg_s)
    f = gains.rate_filter_hz
    rate_loops = (
        (gains.rate_p, gains.rate_i, gains.rate_d, gains.rate_imax, f, 0.0, f),
        (gains.rate_p, gains.rate_i, gains.rate_d, gains.rate_imax, f, 0.0, f),
        (gains.yaw_rate_p, gains.yaw_rate_i, 0.0, gains.yaw_rate_imax, f, gains.yaw_rate_filter_hz, 0.0),
    )
    for axis, (kp, ki, kd, imax, ft, fe, fd) in enumerate(rate_loops):
        g = PID_GAINS + PID_GAIN_SIZE * axis
        p[g : g + PID_GAIN_SIZE] = (
            kp,
            ki,
            kd,
            imax,
            filter_alpha(dt, ft),
            filter_alpha(dt, fe),
            filter_alpha(dt, fd),
        )
    p[MAX_TORQUE : MAX_TORQUE + 3] = max_torque_n_m


def _paper_params(p: list, gains: PaperAttitudeGains, inertia_kg_m2: tuple[float, float, float]):
    p[INERTIA : INERTIA + 3] = inertia_kg_m2
    p[LAMBDA : LAMBDA + 3] = (gains.lambda_rp, gains.lambda_rp, gains.lambda_yaw)
    p[K1 : K1 + 3] = (gains.k1_rp, gains.k1_rp, gains.k1_yaw)
    p[K2 : K2 + 3] = (gains.k2_rp, gains.k2_rp, gains.k2_yaw)
    p[EPS] = gains.sat_eps_rad_s


class InnerLoop:
    """Attitude target + normalised collective throttle -> four actuator values in [0, 1].

    The target is held between calls of :meth:`set_target`; with body rates given it is
    integrated forward by them every step, as ArduCopter's ``input_quaternion`` does in
    GUIDED. The collective throttle t in [0, 1] asks for t * T_max of thrust; the mixer
    turns thrust and torques into rotor thrusts, and ``apply_thrust_curve`` (with the
    autopilot's idea of MOT_THST_EXPO, normally the ESC's true expo) into actuator values.
    """

    def __init__(self, config: SitlConfig, mixer: Mixer, dt: float, initial_quaternion, throttle: float):
        self.dt = dt
        self.mixer = mixer
        params = [0.0] * PARAMS_SIZE
        params[DT] = dt
        if config.sim.inner_loop == "paper-sta":
            params[KIND] = PAPER_STA
            _paper_params(params, config.sim.paper_attitude, config.vehicle.inertia_kg_m2)
        else:
            params[KIND] = ARDUPILOT
            _ardupilot_params(params, config.sim.attitude, mixer.max_torque_n_m, dt)
        params[MAX_THRUST] = mixer.max_thrust_n
        params[MOTOR_THRUST_MAX] = mixer.motor_thrust_max_n
        self.params = state_vector(params)
        q0 = tuple(float(c) for c in initial_quaternion)
        state = [0.0] * STATE_SIZE
        state[DESIRED_Q : DESIRED_Q + 4] = q0
        state[THROTTLE] = float(throttle)
        self.state = state_vector(state)
        relax(self.state, q0)
        self.linearization = ThrustCurve(config.sim.thrust_expo)

    @property
    def linearization(self) -> ThrustCurve:
        """The thrust curve the loop undoes (the autopilot's MOT_THST_EXPO)."""
        return self._linearization

    @linearization.setter
    def linearization(self, curve: ThrustCurve) -> None:
        self._linearization = curve
        self.params[LINEARIZATION : LINEARIZATION + 3] = curve.inverse_constants

    @property
    def throttle(self) -> float:
        return float(self.state[THROTTLE])

    @property
    def desired_quaternion(self) -> tuple[float, float, float, float]:
        return floats(self.state, DESIRED_Q, DESIRED_Q + 4)

    @property
    def desired_rates(self) -> tuple[float, float, float]:
        return floats(self.state, DESIRED_RATES, DESIRED_RATES + 3)

    @property
    def limits(self) -> MixerLimits:
        """Which demands the last step's mixing could not meet."""
        return MixerLimits(*(bool(v) for v in floats(self.state, LIMITS, LIMITS + 4)))

    def set_target(self, quaternion, throttle: float, body_rates=None) -> None:
        """Validated target: finite, quaternion normalised, throttle clamped to [0, 1]."""
        q = tuple(map(float, quaternion))
        rates = _NO_RATES if body_rates is None else tuple(map(float, body_rates))
        if len(q) != 4 or len(rates) != 3:
            raise ValueError("attitude target: need a 4-element quaternion and 3 body rates")
        throttle = float(throttle)
        # one sum for all eight (a NaN or infinity makes it non-finite): this runs every command
        if not math.isfinite(sum(q) + sum(rates) + throttle):
            raise ValueError(f"attitude target must be finite, got q={q}, rates={rates}, throttle={throttle}")
        w, x, y, z = q
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if norm < 1e-6:
            raise ValueError(f"attitude target quaternion has zero norm: {q}")
        # item by item: a numpy slice assignment of a tuple costs more than these eight
        s = self.state
        s[DESIRED_Q] = w / norm
        s[DESIRED_Q + 1] = x / norm
        s[DESIRED_Q + 2] = y / norm
        s[DESIRED_Q + 3] = z / norm
        s[DESIRED_RATES], s[DESIRED_RATES + 1], s[DESIRED_RATES + 2] = rates
        s[THROTTLE] = min(max(throttle, 0.0), 1.0)

    def relax(self, q_body) -> None:
        """Landed at low throttle: forget the shaped target and the integrators."""
        relax(self.state, tuple(q_body))

    def update(self, q_body, gyro, relaxed: bool) -> tuple[float, float, float, float]:
        """One inner-loop step; ``relaxed`` (landed, throttle too low to lift) commands no torque."""
        return inner_loop_update(self.state, self.params, self.mixer.params, tuple(q_body), tuple(gyro), relaxed)
