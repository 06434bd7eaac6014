"""The autopilot's inner loop in the simulator: attitude target + throttle -> motors (docs/method.md#plant).

Two attitude controllers behind one interface, ``torque(q_desired, rate_ff, q_body, gyro,
limits) -> (tau_x, tau_y, tau_z)`` (N m, FRD), chosen by ``sim.inner_loop``:

- ``ardupilot`` (:class:`ArduCopterAttitudeController`): ArduCopter's AC_AttitudeControl
  (docs/arducopter.md#attitude-and-position-controllers): input shaping of the target with ATC_INPUT_TC and the
  acceleration limits, angle P through ``sqrt_controller``, body-rate feed-forward, then
  AC_PID rate loops on the gyro whose outputs, normalised to [-1, 1], are scaled to the
  vehicle's full differential authority (:attr:`Mixer.max_torque_n_m`).
- ``paper-sta`` (:class:`PaperStaAttitudeController`): the paper's super-twisting
  attitude laws (eqs. 30 and 37, gains Table II).

:class:`InnerLoop` holds the target (as GUIDED's ``input_quaternion`` does), runs the
chosen controller every physics step (ArduCopter's 400 Hz loop), mixes with roll/pitch
priority and linearises the thrust with ``apply_thrust_curve`` so a normalised collective
throttle t yields t * T_max (docs/method.md#thrust-mapping). Angle boost is the autopilot's business: the
throttle given here is the final, boosted value.
"""

from __future__ import annotations

import math

from sitl.config import ArduAttitudeGains, PaperAttitudeGains, SitlConfig
from sitl.plant.motors import NO_LIMITS, Mixer, MixerLimits, ThrustCurve
from stwind_companion import frames
from stwind_companion.control.smc import switch

# ArduCopter AC_AttitudeControl constants (AC_AttitudeControl.h).
_RP_CONTROLLER_ACCEL_MIN = math.radians(40.0)  # AC_ATTITUDE_ACCEL_RP_CONTROLLER_MIN_RADSS
_RP_CONTROLLER_ACCEL_MAX = math.radians(720.0)  # AC_ATTITUDE_ACCEL_RP_CONTROLLER_MAX_RADSS
_Y_CONTROLLER_ACCEL_MIN = math.radians(10.0)  # AC_ATTITUDE_ACCEL_Y_CONTROLLER_MIN_RADSS
_Y_CONTROLLER_ACCEL_MAX = math.radians(120.0)  # AC_ATTITUDE_ACCEL_Y_CONTROLLER_MAX_RADSS
_THRUST_ERROR_ANGLE = math.radians(30.0)  # AC_ATTITUDE_THRUST_ERROR_ANGLE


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


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


def _normalized(q) -> tuple[float, float, float, float]:
    w, x, y, z = q
    n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    return (w * n, x * n, y * n, z * n)


def _filter_alpha(dt: float, cutoff_hz: float) -> float:
    """First-order low-pass gain per step (AC_PID::get_filt_alpha); 0 Hz = no filter."""
    if cutoff_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt / (dt + rc)


class RatePid:
    """ArduPilot's AC_PID as the rate loops use it (``update_all``), at a fixed dt.

    Target filter (FLTT), error filter (FLTE), derivative of the filtered error with its
    own filter (FLTD), integrator clamped to IMAX that may only shrink while the mixer
    reports this axis saturated.
    """

    __slots__ = (
        "kp",
        "ki",
        "kd",
        "imax",
        "dt",
        "_t_alpha",
        "_e_alpha",
        "_d_alpha",
        "target",
        "error",
        "derivative",
        "integrator",
        "_fresh",
    )

    def __init__(
        self,
        kp: float,
        ki: float,
        kd: float,
        imax: float,
        dt: float,
        target_filter_hz: float,
        error_filter_hz: float,
        derivative_filter_hz: float,
    ):
        self.kp, self.ki, self.kd, self.imax, self.dt = kp, ki, kd, imax, dt
        self._t_alpha = _filter_alpha(dt, target_filter_hz)
        self._e_alpha = _filter_alpha(dt, error_filter_hz)
        self._d_alpha = _filter_alpha(dt, derivative_filter_hz)
        self.reset()

    def reset(self) -> None:
        self.target = self.error = self.derivative = self.integrator = 0.0
        self._fresh = True

    def update(self, target: float, measurement: float, limit: bool) -> float:
        if self._fresh:  # AC_PID's _reset_filter: start the filters on this sample
            self._fresh = False
            self.target = target
            self.error = target - measurement
            self.derivative = 0.0
        else:
            error_last = self.error
            self.target += self._t_alpha * (target - self.target)
            self.error += self._e_alpha * ((self.target - measurement) - self.error)
            self.derivative += self._d_alpha * ((self.error - error_last) / self.dt - self.derivative)
        e = self.error
        i = self.integrator
        if not limit or (i > 0.0 and e < 0.0) or (i < 0.0 and e > 0.0):
            i += e * self.ki * self.dt
            self.integrator = i = _clamp(i, -self.imax, self.imax)
        return self.kp * e + i + self.kd * self.derivative


class ArduCopterAttitudeController:
    """AC_AttitudeControl_Multi, simplified where noted (reference section 8).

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

    def __init__(self, gains: ArduAttitudeGains, max_torque_n_m: tuple[float, float, float], dt: float):
        self.dt = dt
        self.max_torque_n_m = max_torque_n_m
        self.input_p = 1.0 / max(gains.input_tc_s, 0.01)
        rp_acc = math.radians(gains.accel_max_deg_s2)
        y_acc = math.radians(gains.yaw_accel_max_deg_s2)
        self.shaping_accel = (rp_acc, rp_acc, y_acc)
        self.angle_p = (gains.angle_p, gains.angle_p, gains.yaw_angle_p)
        rp_ctrl = _clamp(0.5 * rp_acc, _RP_CONTROLLER_ACCEL_MIN, _RP_CONTROLLER_ACCEL_MAX)
        y_ctrl = _clamp(0.5 * y_acc, _Y_CONTROLLER_ACCEL_MIN, _Y_CONTROLLER_ACCEL_MAX)
        self.controller_accel = (rp_ctrl, rp_ctrl, y_ctrl)
        self.rate_max = math.radians(gains.rate_max_deg_s)
        f = gains.rate_filter_hz
        self.pids = (
            RatePid(gains.rate_p, gains.rate_i, gains.rate_d, gains.rate_imax, dt, f, 0.0, f),
            RatePid(gains.rate_p, gains.rate_i, gains.rate_d, gains.rate_imax, dt, f, 0.0, f),
            RatePid(gains.yaw_rate_p, gains.yaw_rate_i, 0.0, gains.yaw_rate_imax, dt, f, gains.yaw_rate_filter_hz, 0.0),
        )
        self.target_quaternion = (1.0, 0.0, 0.0, 0.0)
        self.target_rates = (0.0, 0.0, 0.0)  # shaped target angular velocity, target frame

    def reset(self, q_body) -> None:
        """Relax onto the current attitude (ArduCopter's ``relax_attitude_controllers``)."""
        self.target_quaternion = tuple(q_body)
        self.target_rates = (0.0, 0.0, 0.0)
        for pid in self.pids:
            pid.reset()

    def torque(self, q_desired, rate_ff, q_body, gyro, limits: MixerLimits) -> tuple[float, float, float]:
        dt, rmax = self.dt, self.rate_max
        qt = self.target_quaternion
        # 1. Input shaping toward the desired attitude.
        q_shape = frames.quaternion_multiply(frames.quaternion_conjugate(qt), q_desired)
        shape_err = frames.rotation_vector_from_quaternion(q_shape)
        ff = frames.rotate_vector(q_shape, rate_ff)
        shaped = []
        for err, ff_i, prev, acc in zip(shape_err, ff, self.target_rates, self.shaping_accel):
            desired = _clamp(ff_i + sqrt_controller(err, self.input_p, acc, dt), -rmax, rmax)
            shaped.append(_clamp(desired, prev - acc * dt, prev + acc * dt))
        # 2. Angle loop on the error from the body to the (pre-update) target.
        q_err = frames.quaternion_multiply(frames.quaternion_conjugate(q_body), qt)
        ex, ey, ez = frames.rotation_vector_from_quaternion(q_err)
        fx, fy, fz = frames.rotate_vector(q_err, shaped)
        (px, py, pz), (ax, ay, az) = self.angle_p, self.controller_accel
        rx = sqrt_controller(ex, px, ax, dt)
        ry = sqrt_controller(ey, py, ay, dt)
        rz = sqrt_controller(ez, pz, az, dt)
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
        dq = frames.quaternion_from_rotation_vector((shaped[0] * dt, shaped[1] * dt, shaped[2] * dt))
        self.target_quaternion = _normalized(frames.quaternion_multiply(qt, dq))
        self.target_rates = tuple(shaped)
        # 3. Rate loops -> normalised outputs -> torques.
        pr, pp, py_ = self.pids
        lim_rp = limits.roll_pitch
        ur = _clamp(pr.update(_clamp(rx, -rmax, rmax), gyro[0], lim_rp), -1.0, 1.0)
        up = _clamp(pp.update(_clamp(ry, -rmax, rmax), gyro[1], lim_rp), -1.0, 1.0)
        uy = _clamp(py_.update(_clamp(rz, -rmax, rmax), gyro[2], limits.yaw), -1.0, 1.0)
        mx, my, mz = self.max_torque_n_m
        return (ur * mx, up * my, uy * mz)


class PaperStaAttitudeController:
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

    def __init__(self, gains: PaperAttitudeGains, inertia_kg_m2: tuple[float, float, float], dt: float):
        self.dt = dt
        self.inertia = inertia_kg_m2
        self.lambdas = (gains.lambda_rp, gains.lambda_rp, gains.lambda_yaw)
        self.k1 = (gains.k1_rp, gains.k1_rp, gains.k1_yaw)
        self.k2 = (gains.k2_rp, gains.k2_rp, gains.k2_yaw)
        self.eps = gains.sat_eps_rad_s
        self.integrals = [0.0, 0.0, 0.0]

    def reset(self, q_body) -> None:
        self.integrals = [0.0, 0.0, 0.0]

    def torque(self, q_desired, rate_ff, q_body, gyro, limits: MixerLimits) -> tuple[float, float, float]:
        rr, pr, yr = frames.euler_from_quaternion(q_desired)
        r, p, y = frames.euler_from_quaternion(q_body)
        errors = (rr - r, pr - p, frames.wrap_pi(yr - y))
        frozen = (limits.roll_pitch, limits.roll_pitch, limits.yaw)
        accel = []
        for i in range(3):
            e_dot = rate_ff[i] - gyro[i]
            s = e_dot + self.lambdas[i] * errors[i]
            sw = switch(s, self.eps)
            if not frozen[i]:
                self.integrals[i] += sw * self.dt
            accel.append(self.lambdas[i] * e_dot + self.k1[i] * math.sqrt(abs(s)) * sw + self.k2[i] * self.integrals[i])
        ixx, iyy, izz = self.inertia
        wx, wy, wz = gyro
        return (
            ixx * accel[0] - (iyy - izz) * wy * wz,
            iyy * accel[1] - (izz - ixx) * wx * wz,
            izz * accel[2] - (ixx - iyy) * wx * wy,
        )


def make_attitude_controller(config: SitlConfig, mixer: Mixer, dt: float):
    """The controller ``sim.inner_loop`` names."""
    if config.sim.inner_loop == "paper-sta":
        return PaperStaAttitudeController(config.sim.paper_attitude, config.vehicle.inertia_kg_m2, dt)
    return ArduCopterAttitudeController(config.sim.attitude, mixer.max_torque_n_m, dt)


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
        self.controller = make_attitude_controller(config, mixer, dt)
        self.linearization = ThrustCurve(config.sim.thrust_expo)
        self.controller.reset(initial_quaternion)
        self.desired_quaternion = tuple(float(c) for c in initial_quaternion)
        self.desired_rates = (0.0, 0.0, 0.0)
        self.throttle = float(throttle)

    def set_target(self, quaternion, throttle: float, body_rates=None) -> None:
        """Validated target: finite, quaternion normalised, throttle clamped to [0, 1]."""
        q = tuple(float(c) for c in quaternion)
        rates = (0.0, 0.0, 0.0) if body_rates is None else tuple(float(c) for c in body_rates)
        if len(q) != 4 or len(rates) != 3:
            raise ValueError("attitude target: need a 4-element quaternion and 3 body rates")
        values = (*q, *rates, float(throttle))
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"attitude target must be finite, got q={q}, rates={rates}, throttle={throttle}")
        norm = frames.quaternion_norm(q)
        if norm < 1e-6:
            raise ValueError(f"attitude target quaternion has zero norm: {q}")
        self.desired_quaternion = tuple(c / norm for c in q)
        self.desired_rates = rates  # type: ignore[assignment]
        self.throttle = _clamp(float(throttle), 0.0, 1.0)

    def relax(self, q_body) -> None:
        """Landed at low throttle: forget the shaped target and the integrators."""
        self.controller.reset(q_body)
        self.mixer.limits = NO_LIMITS

    def update(self, q_body, gyro, relaxed: bool) -> tuple[float, float, float, float]:
        """One inner-loop step; ``relaxed`` (landed, throttle too low to lift) commands no torque."""
        mixer = self.mixer
        thrust = self.throttle * mixer.max_thrust_n
        if relaxed:
            self.relax(q_body)
            torque = (0.0, 0.0, 0.0)
        else:
            torque = self.controller.torque(self.desired_quaternion, self.desired_rates, q_body, gyro, mixer.limits)
        rates = self.desired_rates
        if rates[0] or rates[1] or rates[2]:
            dq = frames.quaternion_from_rotation_vector((rates[0] * self.dt, rates[1] * self.dt, rates[2] * self.dt))
            self.desired_quaternion = _normalized(frames.quaternion_multiply(self.desired_quaternion, dq))
        f1, f2, f3, f4 = mixer.motor_thrusts(thrust, *torque)
        inv = 1.0 / mixer.motor_thrust_max_n
        act = self.linearization.actuator
        return (act(f1 * inv), act(f2 * inv), act(f3 * inv), act(f4 * inv))
