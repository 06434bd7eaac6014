"""The autopilot's inner loop in the simulator: attitude target + throttle -> motors (docs/method.md#plant).

Two attitude controllers with one signature, ``torque(state, params, q_body, gyro) ->
(tau_x, tau_y, tau_z)`` (N m, FRD), chosen by ``sim.inner_loop``:

- ``ardupilot`` (:func:`ardupilot_torque`): ArduCopter's AC_AttitudeControl
  (docs/arducopter.md#attitude-and-position-controllers): input shaping of the target with ATC_INPUT_TC and the
  acceleration limits, angle P through ``sqrt_controller``, body-rate feed-forward, then
  AC_PID rate loops on the gyro whose outputs, normalised to [-1, 1], are scaled to the
  vehicle's full differential authority (:attr:`Mixer.max_torque_n_m`).
- ``paper-sta`` (:func:`paper_sta_torque`): the paper's super-twisting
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
from sitl.plant.jit import floats, kernel, state_vector
from sitl.plant.motors import Mixer, MixerLimits, ThrustCurve, mixer_motor_thrusts, thrust_actuator
from stwind_companion import frames

# ArduCopter AC_AttitudeControl constants (AC_AttitudeControl.h).
_RP_CONTROLLER_ACCEL_MIN = math.radians(40.0)  # AC_ATTITUDE_ACCEL_RP_CONTROLLER_MIN_RADSS
_RP_CONTROLLER_ACCEL_MAX = math.radians(720.0)  # AC_ATTITUDE_ACCEL_RP_CONTROLLER_MAX_RADSS
_Y_CONTROLLER_ACCEL_MIN = math.radians(10.0)  # AC_ATTITUDE_ACCEL_Y_CONTROLLER_MIN_RADSS
_Y_CONTROLLER_ACCEL_MAX = math.radians(120.0)  # AC_ATTITUDE_ACCEL_Y_CONTROLLER_MAX_RADSS
_THRUST_ERROR_ANGLE = math.radians(30.0)  # AC_ATTITUDE_THRUST_ERROR_ANGLE

# The quaternion helpers of frames, compiled with the kernels that call them.
_qmul = kernel(frames.quaternion_multiply)
_qconj = kernel(frames.quaternion_conjugate)
_rotvec = kernel(frames.rotation_vector_from_quaternion)
_qfromrv = kernel(frames.quaternion_from_rotation_vector)
_rotate = kernel(frames.rotate_vector)
_wrap_pi = kernel(frames.wrap_pi)

# The loop's state vector: the desired attitude (w, x, y, z) and body rates (rad/s) and
# the collective throttle (GUIDED's target); the shaped target attitude and its angular
# velocity (input shaping); per rate loop (roll, pitch, yaw) AC_PID's filtered target,
# error, derivative, integrator and its "fresh" flag; the paper laws' three integrals;
# the mixer's limits of the last step (roll/pitch, yaw, throttle lower, upper; 0/1).
DESIRED_Q, DESIRED_RATES, THROTTLE, TARGET_Q, TARGET_RATES = 0, 4, 7, 8, 12
PID, PID_STATE = 15, 5
STA_INTEGRAL, LIMITS = 30, 33
STATE_SIZE = 37
# The parameter vector: dt; the controller (0 ardupilot, 1 paper-sta); input shaping's P
# and acceleration limits; angle P; the angle controller's acceleration limits; the rate
# limit; per rate loop kp, ki, kd, imax and the target, error, derivative filter gains;
# the full torques (N m); the paper laws' inertia, lambda, K1, K2, boundary layer;
# the thrust linearization's constants; T_max and the rotor's F_max (N).
DT, KIND, INPUT_P, SHAPE_ACC, ANGLE_P, CTRL_ACC, RATE_MAX = 0, 1, 2, 3, 6, 9, 12
PID_GAINS, PID_GAIN_SIZE = 13, 7
MAX_TORQUE, INERTIA, LAMBDA, K1, K2, EPS = 34, 37, 40, 43, 46, 49
LINEARIZATION, MAX_THRUST, MOTOR_THRUST_MAX = 50, 53, 54
PARAMS_SIZE = 55
ARDUPILOT, PAPER_STA = 0.0, 1.0


@kernel
def sqrt_controller(error: float, p: float, second_ord_lim: float, dt: float) -> float:
    """ArduPilot's ``sqrt_controller`` (AP_Math/control.cpp): P near zero, sqrt beyond.

    The response is linear (p * error) inside |error| < lim / p^2 and follows the
    constant-deceleration curve sqrt(2 lim (|error| - lim / (2 p^2))) outside; it never
    asks for more than the error can absorb in one step (|error| / dt).
    """
    if second_ord_lim <= 0.0:
        rate = error * p
    elif p == 0.0:
        rate = math.copysign(math.sqrt(2.0 * second_ord_lim * abs(error)), error)
    else:
        linear_dist = second_ord_lim / (p * p)
        if error > linear_dist:
            rate = math.sqrt(2.0 * second_ord_lim * (error - 0.5 * linear_dist))
        elif error < -linear_dist:
            rate = -math.sqrt(2.0 * second_ord_lim * (-error - 0.5 * linear_dist))
        else:
            rate = error * p
    bound = abs(error) / dt
    return bound if rate > bound else (-bound if rate < -bound else rate)


@kernel
def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


@kernel
def _normalized(q) -> tuple[float, float, float, float]:
    w, x, y, z = q
    n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    return (w * n, x * n, y * n, z * n)


@kernel
def euler_from_quaternion(q) -> tuple[float, float, float]:
    """frames.euler_from_quaternion as a kernel (numba cannot compile that one: it converts with
    float()); the same operations, the same results, ~3x faster from Python when compiled."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


@kernel
def _switch(x: float, eps: float) -> float:
    """control.smc.switch (sgn, or sat(x / eps) with a boundary layer), which numba cannot call."""
    if eps > 0.0:
        u = x / eps
        return 1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def _filter_alpha(dt: float, cutoff_hz: float) -> float:
    """First-order low-pass gain per step (AC_PID::get_filt_alpha); 0 Hz = no filter."""
    if cutoff_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt / (dt + rc)


@kernel
def _quaternion(s, at: int) -> tuple[float, float, float, float]:
    return (s[at], s[at + 1], s[at + 2], s[at + 3])


@kernel
def rate_pid(s, p, axis: int, target: float, measurement: float, limit: bool) -> float:
    """ArduPilot's AC_PID as the rate loops use it (``update_all``) at the loop's fixed dt.

    Target filter (FLTT), error filter (FLTE), derivative of the filtered error with its
    own filter (FLTD), integrator clamped to IMAX that may only shrink while the mixer
    reports this axis saturated.
    """
    k = PID + PID_STATE * axis
    g = PID_GAINS + PID_GAIN_SIZE * axis
    dt = p[DT]
    if s[k + 4] != 0.0:  # AC_PID's _reset_filter: start the filters on this sample
        s[k + 4] = 0.0
        s[k] = target
        s[k + 1] = target - measurement
        s[k + 2] = 0.0
    else:
        error_last = s[k + 1]
        s[k] += p[g + 4] * (target - s[k])
        s[k + 1] += p[g + 5] * ((s[k] - measurement) - s[k + 1])
        s[k + 2] += p[g + 6] * ((s[k + 1] - error_last) / dt - s[k + 2])
    e = s[k + 1]
    i = s[k + 3]
    if not limit or (i > 0.0 and e < 0.0) or (i < 0.0 and e > 0.0):
        i += e * p[g + 1] * dt
        i = _clamp(i, -p[g + 3], p[g + 3])
        s[k + 3] = i
    return p[g] * e + i + p[g + 2] * s[k + 2]


@kernel
def _shaped_rate(err: float, ff: float, prev: float, acc: float, input_p: float, dt: float, rmax: float) -> float:
    desired = _clamp(ff + sqrt_controller(err, input_p, acc, dt), -rmax, rmax)
    return _clamp(desired, prev - acc * dt, prev + acc * dt)


@kernel
def ardupilot_torque(s, p, q_body, gyro) -> tuple[float, float, float]:
    """AC_AttitudeControl_Multi, simplified where noted (docs/arducopter.md#attitude-and-position-controllers).

    Per step:
    1. input shaping (``input_quaternion``): the error from the shaped target to the
       desired attitude drives ``sqrt_controller(err, 1/ATC_INPUT_TC, ACCEL_MAX)`` plus the
       desired body rates as feed-forward; the target's angular velocity moves toward it
       at most ACCEL_MAX * dt per step, and the target attitude integrates it;
    2. angle loop: the rotation vector from the body to the target attitude through
       ``sqrt_controller(err, ATC_ANG_*_P, clamp(ACCEL_MAX/2))``, plus the shaped target
       rate rotated into the body frame (faded out when the tilt error exceeds 30 deg);
    3. rate loops (AC_PID) on the gyro -> normalised outputs in [-1, 1] -> torque.

    Simplification: ArduCopter splits the error into a thrust-vector part and a heading
    part (``thrust_heading_rotation_angles``); here it is the full rotation vector of
    q_body^-1 q_target, which equals that split to first order and differs only for
    large simultaneous tilt and heading errors.
    """
    dt, rmax, input_p = p[DT], p[RATE_MAX], p[INPUT_P]
    qt = _quaternion(s, TARGET_Q)
    # 1. Input shaping toward the desired attitude.
    q_shape = _qmul(_qconj(qt), _quaternion(s, DESIRED_Q))
    sex, sey, sez = _rotvec(q_shape)
    ffx, ffy, ffz = _rotate(q_shape, (s[DESIRED_RATES], s[DESIRED_RATES + 1], s[DESIRED_RATES + 2]))
    sx = _shaped_rate(sex, ffx, s[TARGET_RATES], p[SHAPE_ACC], input_p, dt, rmax)
    sy = _shaped_rate(sey, ffy, s[TARGET_RATES + 1], p[SHAPE_ACC + 1], input_p, dt, rmax)
    sz = _shaped_rate(sez, ffz, s[TARGET_RATES + 2], p[SHAPE_ACC + 2], input_p, dt, rmax)
    # 2. Angle loop on the error from the body to the (pre-update) target.
    q_err = _qmul(_qconj(q_body), qt)
    ex, ey, ez = _rotvec(q_err)
    fx, fy, fz = _rotate(q_err, (sx, sy, sz))
    rx = sqrt_controller(ex, p[ANGLE_P], p[CTRL_ACC], dt)
    ry = sqrt_controller(ey, p[ANGLE_P + 1], p[CTRL_ACC + 1], dt)
    rz = sqrt_controller(ez, p[ANGLE_P + 2], p[CTRL_ACC + 2], dt)
    tilt_err = math.hypot(ex, ey)
    if tilt_err <= _THRUST_ERROR_ANGLE:
        rx, ry, rz = rx + fx, ry + fy, rz + fz
    elif tilt_err <= 2.0 * _THRUST_ERROR_ANGLE:
        k = 1.0 - (tilt_err - _THRUST_ERROR_ANGLE) / _THRUST_ERROR_ANGLE
        rx, ry = rx + k * fx, ry + k * fy
        rz = gyro[2] * (1.0 - k) + (rz + fz) * k
    else:  # upright first: hold the current yaw rate
        rz = gyro[2]
    # Advance the target by its angular velocity.
    dq = _qfromrv((sx * dt, sy * dt, sz * dt))
    s[TARGET_Q], s[TARGET_Q + 1], s[TARGET_Q + 2], s[TARGET_Q + 3] = _normalized(_qmul(qt, dq))
    s[TARGET_RATES], s[TARGET_RATES + 1], s[TARGET_RATES + 2] = sx, sy, sz
    # 3. Rate loops -> normalised outputs -> torques.
    lim_rp, lim_yaw = s[LIMITS] != 0.0, s[LIMITS + 1] != 0.0
    ur = _clamp(rate_pid(s, p, 0, _clamp(rx, -rmax, rmax), gyro[0], lim_rp), -1.0, 1.0)
    up = _clamp(rate_pid(s, p, 1, _clamp(ry, -rmax, rmax), gyro[1], lim_rp), -1.0, 1.0)
    uy = _clamp(rate_pid(s, p, 2, _clamp(rz, -rmax, rmax), gyro[2], lim_yaw), -1.0, 1.0)
    return (ur * p[MAX_TORQUE], up * p[MAX_TORQUE + 1], uy * p[MAX_TORQUE + 2])


@kernel
def _sta_axis(s, p, axis: int, error: float, rate_ff: float, rate: float, frozen: bool) -> float:
    e_dot = rate_ff - rate
    surface = e_dot + p[LAMBDA + axis] * error
    sw = _switch(surface, p[EPS])
    if not frozen:
        s[STA_INTEGRAL + axis] += sw * p[DT]
    return (
        p[LAMBDA + axis] * e_dot + p[K1 + axis] * math.sqrt(abs(surface)) * sw + p[K2 + axis] * s[STA_INTEGRAL + axis]
    )


@kernel
def paper_sta_torque(s, p, q_body, gyro) -> tuple[float, float, float]:
    """The paper's super-twisting attitude laws (eqs. 30, 37; Table II), an option of the simulator.

    Per axis (phi, theta, psi), with e = angle_r - angle (yaw wrapped), e' = rate_r - rate,
    the surface s = e' + lambda e and I = INT sw(s) dt:

        tau_phi   = Ixx (lambda e_phi'   + K1 sqrt|s| sw(s) + K2 I) - (Iyy - Izz) q r
        tau_theta = Iyy (lambda e_theta' + K1 sqrt|s| sw(s) + K2 I) - (Izz - Ixx) p r
        tau_psi   = Izz (lambda e_psi'   + K1 sqrt|s| sw(s) + K2 I) - (Ixx - Iyy) p q

    which gives s' = -K1 sqrt|s| sw(s) - K2 INT sw(s) + w (the STA form of eq. 17). The
    paper prints the STA terms with a minus sign: with its own e = r - x that sign is
    destabilising, so the sign that makes s' the STA is used (the paper's printed signs are
    inconsistent). The K gains act on angular acceleration (scaled by I, as eq. 28 does
    for altitude). As the paper says (Assumption 5), Euler rates are taken as the body
    rates and the desired angular accelerations are dropped; the unknown wind moment M
    is left to the STA. sw = sgn, or sat(s/eps) with ``sat_eps_rad_s`` > 0 (paper eq. 54).
    The integrals freeze while the mixer saturates that axis.
    """
    rr, pr, yr = euler_from_quaternion(_quaternion(s, DESIRED_Q))
    r, pitch, y = euler_from_quaternion(q_body)
    lim_rp, lim_yaw = s[LIMITS] != 0.0, s[LIMITS + 1] != 0.0
    wx, wy, wz = gyro
    a0 = _sta_axis(s, p, 0, rr - r, s[DESIRED_RATES], wx, lim_rp)
    a1 = _sta_axis(s, p, 1, pr - pitch, s[DESIRED_RATES + 1], wy, lim_rp)
    a2 = _sta_axis(s, p, 2, _wrap_pi(yr - y), s[DESIRED_RATES + 2], wz, lim_yaw)
    ixx, iyy, izz = p[INERTIA], p[INERTIA + 1], p[INERTIA + 2]
    return (
        ixx * a0 - (iyy - izz) * wy * wz,
        iyy * a1 - (izz - ixx) * wx * wz,
        izz * a2 - (ixx - iyy) * wx * wy,
    )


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
        dq = _qfromrv((r0 * dt, r1 * dt, r2 * dt))
        q = _normalized(_qmul(_quaternion(s, DESIRED_Q), dq))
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
    rp_ctrl = _clamp(0.5 * rp_acc, _RP_CONTROLLER_ACCEL_MIN, _RP_CONTROLLER_ACCEL_MAX)
    y_ctrl = _clamp(0.5 * y_acc, _Y_CONTROLLER_ACCEL_MIN, _Y_CONTROLLER_ACCEL_MAX)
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
            _filter_alpha(dt, ft),
            _filter_alpha(dt, fe),
            _filter_alpha(dt, fd),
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
        rates = (0.0, 0.0, 0.0) if body_rates is None else tuple(map(float, body_rates))
        if len(q) != 4 or len(rates) != 3:
            raise ValueError("attitude target: need a 4-element quaternion and 3 body rates")
        throttle = float(throttle)
        if not all(map(math.isfinite, (*q, *rates, throttle))):
            raise ValueError(f"attitude target must be finite, got q={q}, rates={rates}, throttle={throttle}")
        norm = frames.quaternion_norm(q)
        if norm < 1e-6:
            raise ValueError(f"attitude target quaternion has zero norm: {q}")
        # item by item: a numpy slice assignment of a tuple costs more than these eight
        s = self.state
        s[DESIRED_Q] = q[0] / norm
        s[DESIRED_Q + 1] = q[1] / norm
        s[DESIRED_Q + 2] = q[2] / norm
        s[DESIRED_Q + 3] = q[3] / norm
        s[DESIRED_RATES], s[DESIRED_RATES + 1], s[DESIRED_RATES + 2] = rates
        s[THROTTLE] = min(max(throttle, 0.0), 1.0)

    def relax(self, q_body) -> None:
        """Landed at low throttle: forget the shaped target and the integrators."""
        relax(self.state, tuple(q_body))

    def update(self, q_body, gyro, relaxed: bool) -> tuple[float, float, float, float]:
        """One inner-loop step; ``relaxed`` (landed, throttle too low to lift) commands no torque."""
        return inner_loop_update(self.state, self.params, self.mixer.params, tuple(q_body), tuple(gyro), relaxed)
