"""The two attitude laws of the simulator's inner loop, as kernels on its state vector
(docs/method.md#plant), and the layout of that vector and of its parameters.

``torque(state, params, q_body, gyro) -> (tau_x, tau_y, tau_z)`` (N m, FRD):
:func:`ardupilot_torque` (ArduCopter's AC_AttitudeControl, docs/arducopter.md#attitude-and-position-controllers)
and :func:`paper_sta_torque` (the paper's super-twisting attitude laws). :mod:`sitl.plant.inner_loop`
holds the target, chooses the law and mixes.
"""

from __future__ import annotations

import math

from sitl.plant.jit import kernel
from stwind_companion import frames

# ArduCopter AC_AttitudeControl constants (AC_AttitudeControl.h).
RP_CONTROLLER_ACCEL_MIN = math.radians(40.0)  # AC_ATTITUDE_ACCEL_RP_CONTROLLER_MIN_RADSS
RP_CONTROLLER_ACCEL_MAX = math.radians(720.0)  # AC_ATTITUDE_ACCEL_RP_CONTROLLER_MAX_RADSS
Y_CONTROLLER_ACCEL_MIN = math.radians(10.0)  # AC_ATTITUDE_ACCEL_Y_CONTROLLER_MIN_RADSS
Y_CONTROLLER_ACCEL_MAX = math.radians(120.0)  # AC_ATTITUDE_ACCEL_Y_CONTROLLER_MAX_RADSS
THRUST_ERROR_ANGLE = math.radians(30.0)  # AC_ATTITUDE_THRUST_ERROR_ANGLE

# The quaternion helpers of frames, compiled with the kernels that call them.
quaternion_multiply = kernel(frames.quaternion_multiply)
quaternion_conjugate = kernel(frames.quaternion_conjugate)
rotation_vector_from_quaternion = kernel(frames.rotation_vector_from_quaternion)
quaternion_from_rotation_vector = kernel(frames.quaternion_from_rotation_vector)
rotate_vector = kernel(frames.rotate_vector)
wrap_pi = kernel(frames.wrap_pi)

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
def clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


@kernel
def normalized(q) -> tuple[float, float, float, float]:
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
def switch(x: float, eps: float) -> float:
    """control.smc.switch (sgn, or sat(x / eps) with a boundary layer), which numba cannot call."""
    if eps > 0.0:
        u = x / eps
        return 1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def filter_alpha(dt: float, cutoff_hz: float) -> float:
    """First-order low-pass gain per step (AC_PID::get_filt_alpha); 0 Hz = no filter."""
    if cutoff_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt / (dt + rc)


@kernel
def quaternion_at(s, at: int) -> tuple[float, float, float, float]:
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
        i = clamp(i, -p[g + 3], p[g + 3])
        s[k + 3] = i
    return p[g] * e + i + p[g + 2] * s[k + 2]


@kernel
def shaped_rate(err: float, ff: float, prev: float, acc: float, input_p: float, dt: float, rmax: float) -> float:
    desired = clamp(ff + sqrt_controller(err, input_p, acc, dt), -rmax, rmax)
    return clamp(desired, prev - acc * dt, prev + acc * dt)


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
    qt = quaternion_at(s, TARGET_Q)
    # 1. Input shaping toward the desired attitude.
    q_shape = quaternion_multiply(quaternion_conjugate(qt), quaternion_at(s, DESIRED_Q))
    sex, sey, sez = rotation_vector_from_quaternion(q_shape)
    ffx, ffy, ffz = rotate_vector(q_shape, (s[DESIRED_RATES], s[DESIRED_RATES + 1], s[DESIRED_RATES + 2]))
    sx = shaped_rate(sex, ffx, s[TARGET_RATES], p[SHAPE_ACC], input_p, dt, rmax)
    sy = shaped_rate(sey, ffy, s[TARGET_RATES + 1], p[SHAPE_ACC + 1], input_p, dt, rmax)
    sz = shaped_rate(sez, ffz, s[TARGET_RATES + 2], p[SHAPE_ACC + 2], input_p, dt, rmax)
    # 2. Angle loop on the error from the body to the (pre-update) target.
    q_err = quaternion_multiply(quaternion_conjugate(q_body), qt)
    ex, ey, ez = rotation_vector_from_quaternion(q_err)
    fx, fy, fz = rotate_vector(q_err, (sx, sy, sz))
    rx = sqrt_controller(ex, p[ANGLE_P], p[CTRL_ACC], dt)
    ry = sqrt_controller(ey, p[ANGLE_P + 1], p[CTRL_ACC + 1], dt)
    rz = sqrt_controller(ez, p[ANGLE_P + 2], p[CTRL_ACC + 2], dt)
    tilt_err = math.hypot(ex, ey)
    if tilt_err <= THRUST_ERROR_ANGLE:
        rx, ry, rz = rx + fx, ry + fy, rz + fz
    elif tilt_err <= 2.0 * THRUST_ERROR_ANGLE:
        k = 1.0 - (tilt_err - THRUST_ERROR_ANGLE) / THRUST_ERROR_ANGLE
        rx, ry = rx + k * fx, ry + k * fy
        rz = gyro[2] * (1.0 - k) + (rz + fz) * k
    else:  # upright first: hold the current yaw rate
        rz = gyro[2]
    # Advance the target by its angular velocity.
    dq = quaternion_from_rotation_vector((sx * dt, sy * dt, sz * dt))
    s[TARGET_Q], s[TARGET_Q + 1], s[TARGET_Q + 2], s[TARGET_Q + 3] = normalized(quaternion_multiply(qt, dq))
    s[TARGET_RATES], s[TARGET_RATES + 1], s[TARGET_RATES + 2] = sx, sy, sz
    # 3. Rate loops -> normalised outputs -> torques.
    lim_rp, lim_yaw = s[LIMITS] != 0.0, s[LIMITS + 1] != 0.0
    ur = clamp(rate_pid(s, p, 0, clamp(rx, -rmax, rmax), gyro[0], lim_rp), -1.0, 1.0)
    up = clamp(rate_pid(s, p, 1, clamp(ry, -rmax, rmax), gyro[1], lim_rp), -1.0, 1.0)
    uy = clamp(rate_pid(s, p, 2, clamp(rz, -rmax, rmax), gyro[2], lim_yaw), -1.0, 1.0)
    return (ur * p[MAX_TORQUE], up * p[MAX_TORQUE + 1], uy * p[MAX_TORQUE + 2])


@kernel
def sta_axis(s, p, axis: int, error: float, rate_ff: float, rate: float, frozen: bool) -> float:
    e_dot = rate_ff - rate
    surface = e_dot + p[LAMBDA + axis] * error
    sw = switch(surface, p[EPS])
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
    rr, pr, yr = euler_from_quaternion(quaternion_at(s, DESIRED_Q))
    r, pitch, y = euler_from_quaternion(q_body)
    lim_rp, lim_yaw = s[LIMITS] != 0.0, s[LIMITS + 1] != 0.0
    wx, wy, wz = gyro
    a0 = sta_axis(s, p, 0, rr - r, s[DESIRED_RATES], wx, lim_rp)
    a1 = sta_axis(s, p, 1, pr - pitch, s[DESIRED_RATES + 1], wy, lim_rp)
    a2 = sta_axis(s, p, 2, wrap_pi(yr - y), s[DESIRED_RATES + 2], wz, lim_yaw)
    ixx, iyy, izz = p[INERTIA], p[INERTIA + 1], p[INERTIA + 2]
    return (
        ixx * a0 - (iyy - izz) * wy * wz,
        iyy * a1 - (izz - ixx) * wx * wz,
        izz * a2 - (ixx - iyy) * wx * wy,
    )
