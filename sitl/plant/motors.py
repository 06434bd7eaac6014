"""Rotors, mixer and ESC thrust curve of the simulated quadrotor (docs/method.md#plant, docs/method.md#thrust-mapping).

Geometry and sign conventions (body frame FRD: x forward, y right, z down)
--------------------------------------------------------------------------
A rotor at body position (x_i, y_i) pushing with thrust F_i along -z produces the torque
r x F = (-y_i F_i, x_i F_i, 0), and its reaction (drag) torque on the body is
s_i (Kt/Kf) F_i about +z, where s_i = +1 for a propeller spinning counter-clockwise seen
from above (its drag torque turns the body clockwise seen from above, i.e. positive FRD
yaw, nose to the right) and s_i = -1 for a clockwise one.

Positive FRD torques: roll = right wing down, pitch = nose up, yaw = nose right.

``plus`` (paper Fig. 1, docs/method.md#plant), arm length l::

            3 (front, CCW)
    4 (left, CW)      2 (right, CW)
            1 (rear, CCW)

    T = F1 + F2 + F3 + F4
    tau_phi   = (F4 - F2) l          more thrust on the left rotor rolls right wing down
    tau_theta = (F3 - F1) l          more thrust on the front rotor pitches nose up
    tau_psi   = (tau1 + tau3) - (tau2 + tau4)

These are exactly the formulas of docs/method.md#plant read in FRD: they fix rotor 3 at the front,
1 at the rear, 2 on the right and 4 on the left, and 1/3 spinning CCW (seen from above).

``x`` (ArduCopter QUAD/X numbering), rotors at 45 deg, lever arm l/sqrt(2)::

    3 (front-left, CW)     1 (front-right, CCW)
    2 (rear-left, CCW)     4 (rear-right, CW)

ESC curve and its linearisation
-------------------------------
A motor command ("actuator", like ArduCopter's PWM fraction) a in [0, 1] makes the rotor
settle at the thrust fraction f = (1 - e) a + e a^2 of its maximum thrust, e =
MOT_THST_EXPO (``sim.thrust_expo``). The autopilot undoes that curve with ArduCopter's
``apply_thrust_curve`` inverse, a = ((e - 1) + sqrt((1 - e)^2 + 4 e f)) / (2 e), so the
thrust produced is proportional to the value commanded (docs/method.md#thrust-mapping). ArduCopter's
MOT_SPIN_MIN/MAX are not modelled: a spans the rotor's whole range [w_min, w_max].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl.config import VehicleConfig
from sitl.plant.jit import floats, kernel, state_vector

# (x / l, y / l, spin s_i) per rotor, in motor-number order 1..4 (see module docstring).
_SQRT_HALF = math.sqrt(0.5)
FRAME_LAYOUTS: dict[str, tuple[tuple[float, float, float], ...]] = {
    "plus": ((-1.0, 0.0, 1.0), (0.0, 1.0, -1.0), (1.0, 0.0, 1.0), (0.0, -1.0, -1.0)),
    "x": (
        (_SQRT_HALF, _SQRT_HALF, 1.0),
        (-_SQRT_HALF, -_SQRT_HALF, 1.0),
        (_SQRT_HALF, -_SQRT_HALF, -1.0),
        (-_SQRT_HALF, _SQRT_HALF, -1.0),
    ),
}


@kernel
def thrust_fraction(actuator: float, one_minus_e: float, expo: float) -> float:
    """ESC side of :class:`ThrustCurve`, on its constants."""
    a = 0.0 if actuator < 0.0 else (1.0 if actuator > 1.0 else actuator)
    return one_minus_e * a + expo * a * a


@kernel
def thrust_actuator(thrust_fraction: float, one_minus_e: float, sq_one_minus_e: float, four_e: float) -> float:
    """Autopilot side of :class:`ThrustCurve`, on its constants."""
    f = 0.0 if thrust_fraction < 0.0 else (1.0 if thrust_fraction > 1.0 else thrust_fraction)
    a = 2.0 * f / (one_minus_e + math.sqrt(sq_one_minus_e + four_e * f))
    return a if a < 1.0 else 1.0  # rounding can give 1 + 2e-16 at full thrust


class ThrustCurve:
    """ESC/motor thrust curve f(a) = (1 - e) a + e a^2 and ArduCopter's inverse of it."""

    __slots__ = ("expo", "_one_minus_e", "_sq_one_minus_e", "_four_e")

    def __init__(self, expo: float):
        if not 0.0 <= expo < 1.0:
            raise ValueError(f"thrust expo must be in [0, 1), got {expo}")
        self.expo = float(expo)
        self._one_minus_e = 1.0 - self.expo
        self._sq_one_minus_e = self._one_minus_e**2
        self._four_e = 4.0 * self.expo

    @property
    def inverse_constants(self) -> tuple[float, float, float]:
        """(1 - e, (1 - e)^2, 4 e): what :func:`thrust_actuator` takes."""
        return (self._one_minus_e, self._sq_one_minus_e, self._four_e)

    def thrust_fraction(self, actuator: float) -> float:
        """ESC side: actuator a in [0, 1] (clamped) -> steady thrust fraction of the maximum."""
        return thrust_fraction(actuator, self._one_minus_e, self.expo)

    def actuator(self, thrust_fraction: float) -> float:
        """Autopilot side (``apply_thrust_curve``): thrust fraction in [0, 1] (clamped) -> a.

        ((e - 1) + sqrt((1 - e)^2 + 4 e f)) / (2 e), written as 2 f / ((1 - e) + sqrt(...))
        so it stays exact as e -> 0 (no cancellation; e = 0 gives a = f).
        """
        return thrust_actuator(thrust_fraction, self._one_minus_e, self._sq_one_minus_e, self._four_e)


@dataclass(frozen=True, slots=True)
class MixerLimits:
    """Which demands the last :meth:`Mixer.motor_thrusts` call could not meet (for anti-windup)."""

    roll_pitch: bool = False
    yaw: bool = False
    throttle_lower: bool = False
    throttle_upper: bool = False


NO_LIMITS = MixerLimits()

# The mixer's parameter vector: the wrench rows tau_x, tau_y, tau_z per rotor thrust (the
# collective row is all ones), the inverse's roll, pitch and yaw columns, F_min, F_max.
ROW_X, ROW_Y, ROW_Z, COL_ROLL, COL_PITCH, COL_YAW = 0, 4, 8, 12, 16, 20
F_MIN, F_MAX = 24, 25
MIXER_SIZE = 26


class Mixer:
    """Collective thrust + body torques <-> per-rotor thrusts for the ``plus`` or ``x`` frame.

    Forward (:meth:`wrench`): the formulas of docs/method.md#plant. Inverse (:meth:`motor_thrusts`): the
    exact matrix inverse when the demand is feasible; otherwise, like ArduCopter's
    ``AP_MotorsMatrix::output_armed_stabilizing``, roll/pitch keep priority over yaw and
    both over the collective: roll/pitch are scaled down only if they alone do not fit
    in the rotors' thrust span, yaw is then cut to the room left (it may lower the
    collective, never raise it above the demand), and the collective is shifted last so
    every rotor stays within [F_min, F_max]; roll/pitch alone may raise it. Feasible
    demands are met exactly. (ArduCopter's throttle-mix terms, which let it raise the
    collective toward hover for authority, are left out.)
    """

    def __init__(self, vehicle: VehicleConfig):
        layout = FRAME_LAYOUTS[vehicle.frame]
        arm = vehicle.arm_length_m
        self.torque_ratio_m = vehicle.torque_coefficient_n_m_s2 / vehicle.thrust_coefficient_n_s2
        self.positions_m = tuple((x * arm, y * arm) for x, y, _ in layout)
        self.spins = tuple(s for _, _, s in layout)
        self.motor_thrust_max_n = vehicle.thrust_coefficient_n_s2 * vehicle.max_rotor_speed_rad_s**2
        self.motor_thrust_min_n = vehicle.thrust_coefficient_n_s2 * vehicle.min_rotor_speed_rad_s**2
        self.max_thrust_n = 4.0 * self.motor_thrust_max_n
        # Rows T, tau_x, tau_y, tau_z per rotor thrust (see module docstring).
        matrix = np.array(
            [
                [1.0] * 4,
                [-y for _, y in self.positions_m],
                [x for x, _ in self.positions_m],
                [s * self.torque_ratio_m for s in self.spins],
            ]
        )
        inverse = np.linalg.inv(matrix)
        if not np.allclose(inverse[:, 0], 0.25):
            raise ValueError("mixer: the collective must split evenly over the four rotors")  # both layouts do
        self._rows = tuple(tuple(float(v) for v in row) for row in matrix)
        self._roll_col = tuple(float(v) for v in inverse[:, 1])
        self._pitch_col = tuple(float(v) for v in inverse[:, 2])
        self._yaw_col = tuple(float(v) for v in inverse[:, 3])
        self.params = state_vector(
            [*self._rows[1], *self._rows[2], *self._rows[3], *self._roll_col, *self._pitch_col, *self._yaw_col]
            + [self.motor_thrust_min_n, self.motor_thrust_max_n]
        )
        # ArduCopter's normalised mixer: an input of 1 moves each rotor by up to half of
        # its thrust range, so full authority is 0.5 F_max times the sum of the levers.
        half = 0.5 * self.motor_thrust_max_n
        self.max_torque_n_m = (
            half * sum(abs(y) for _, y in self.positions_m),
            half * sum(abs(x) for x, _ in self.positions_m),
            half * 4.0 * self.torque_ratio_m,
        )
        self.limits = NO_LIMITS

    def wrench(self, thrusts_n) -> tuple[float, float, float, float]:
        """Per-rotor thrusts (N) -> (T, tau_x, tau_y, tau_z) in N and N m, FRD."""
        f1, f2, f3, f4 = thrusts_n
        return mixer_wrench(self.params, f1, f2, f3, f4)

    def motor_thrusts(
        self, thrust_n: float, tau_x: float, tau_y: float, tau_z: float
    ) -> tuple[float, float, float, float]:
        """Desired (T, torques) -> per-rotor thrusts in [F_min, F_max], with ArduCopter's priorities.

        Sets :attr:`limits` to say which demands were cut (read by the rate loops' anti-windup).
        """
        f1, f2, f3, f4, rp, yaw, lower, upper = mixer_motor_thrusts(self.params, thrust_n, tau_x, tau_y, tau_z)
        self.limits = (
            MixerLimits(bool(rp), bool(yaw), bool(lower), bool(upper)) if rp or yaw or lower or upper else NO_LIMITS
        )
        return (f1, f2, f3, f4)


@kernel
def mixer_wrench(p, f1: float, f2: float, f3: float, f4: float) -> tuple[float, float, float, float]:
    """:meth:`Mixer.wrench` on the mixer's parameter vector ``p``."""
    return (
        f1 + f2 + f3 + f4,
        p[ROW_X] * f1 + p[ROW_X + 1] * f2 + p[ROW_X + 2] * f3 + p[ROW_X + 3] * f4,
        p[ROW_Y] * f1 + p[ROW_Y + 1] * f2 + p[ROW_Y + 2] * f3 + p[ROW_Y + 3] * f4,
        p[ROW_Z] * f1 + p[ROW_Z + 1] * f2 + p[ROW_Z + 2] * f3 + p[ROW_Z + 3] * f4,
    )


@kernel
def mixer_motor_thrusts(p, thrust_n: float, tau_x: float, tau_y: float, tau_z: float):
    """:meth:`Mixer.motor_thrusts` on ``p``: (F1..F4, then 1.0 / 0.0 for each of MixerLimits' flags)."""
    lo, hi = p[F_MIN], p[F_MAX]
    c = 0.25 * thrust_n
    rp = (
        p[COL_ROLL] * tau_x + p[COL_PITCH] * tau_y,
        p[COL_ROLL + 1] * tau_x + p[COL_PITCH + 1] * tau_y,
        p[COL_ROLL + 2] * tau_x + p[COL_PITCH + 2] * tau_y,
        p[COL_ROLL + 3] * tau_x + p[COL_PITCH + 3] * tau_y,
    )
    yw = (p[COL_YAW] * tau_z, p[COL_YAW + 1] * tau_z, p[COL_YAW + 2] * tau_z, p[COL_YAW + 3] * tau_z)
    d = (rp[0] + yw[0], rp[1] + yw[1], rp[2] + yw[2], rp[3] + yw[3])
    d_min, d_max = min(d[0], d[1], d[2], d[3]), max(d[0], d[1], d[2], d[3])
    if lo <= c + d_min and c + d_max <= hi:  # feasible: the exact inverse
        return (c + d[0], c + d[1], c + d[2], c + d[3], 0.0, 0.0, 0.0, 0.0)
    span = hi - lo
    rp_range = max(rp[0], rp[1], rp[2], rp[3]) - min(rp[0], rp[1], rp[2], rp[3])
    limit_rp = rp_range > span
    if limit_rp:
        scale = span / rp_range
        rp = (rp[0] * scale, rp[1] * scale, rp[2] * scale, rp[3] * scale)
    # Yaw: the largest fraction k in [0, 1] that still fits in the span for some collective
    # (every pair of rotors: (rp_i - rp_j) + k (yw_i - yw_j) <= span) without needing a
    # collective above the demand (rp_j + k yw_j >= F_min - c): as in ArduCopter,
    # yaw may lower the collective at high throttle but never raises it at low throttle.
    k = 1.0
    for i in range(4):
        for j in range(4):
            dy = yw[i] - yw[j]
            if dy > 0.0:
                k = min(k, (span - (rp[i] - rp[j])) / dy)
        if yw[i] < 0.0:
            k = min(k, max(c + rp[i] - lo, 0.0) / -yw[i])
    k = max(k, 0.0)
    d = (rp[0] + k * yw[0], rp[1] + k * yw[1], rp[2] + k * yw[2], rp[3] + k * yw[3])
    # The collective last: as close to the demand as the rotor range allows.
    c_low, c_high = lo - min(d[0], d[1], d[2], d[3]), hi - max(d[0], d[1], d[2], d[3])
    c_used = min(max(c, c_low), c_high)
    return (
        c_used + d[0],
        c_used + d[1],
        c_used + d[2],
        c_used + d[3],
        1.0 if limit_rp else 0.0,
        1.0 if k < 1.0 else 0.0,
        1.0 if c_used > c else 0.0,
        1.0 if c_used < c else 0.0,
    )


# The motors' parameter vector: exp(-dt / tau_m), w_max, w_min, Kf, the ESC curve's 1 - e and e.
DECAY, W_MAX, W_MIN, KF, ESC_ONE_MINUS_E, ESC_EXPO = range(6)


@kernel
def commanded_speed(p, actuator: float) -> float:
    """Steady rotor speed (rad/s) an actuator value settles at (motor parameters ``p``)."""
    w = p[W_MAX] * math.sqrt(thrust_fraction(actuator, p[ESC_ONE_MINUS_E], p[ESC_EXPO]))
    return w if w > p[W_MIN] else p[W_MIN]


@kernel
def motors_step(w, p, a1: float, a2: float, a3: float, a4: float) -> None:
    """Advance the rotor speeds ``w`` over one step with the actuator values held."""
    k = p[DECAY]
    c1, c2, c3, c4 = commanded_speed(p, a1), commanded_speed(p, a2), commanded_speed(p, a3), commanded_speed(p, a4)
    w[0], w[1], w[2], w[3] = c1 + (w[0] - c1) * k, c2 + (w[1] - c2) * k, c3 + (w[2] - c3) * k, c4 + (w[3] - c4) * k


@kernel
def motors_spin_down(w, p) -> None:
    """One step disarmed: each rotor coasts toward rest with the same lag."""
    k = p[DECAY]
    w[0], w[1], w[2], w[3] = w[0] * k, w[1] * k, w[2] * k, w[3] * k


class Motors:
    """Four rotors: ESC curve, first-order speed lag (exact), saturation, F = Kf w^2.

    The speed follows w' = (w_cmd - w) / tau_m, integrated exactly over a step with the
    command held: w <- w_cmd + (w - w_cmd) exp(-dt / tau_m) (docs/method.md#plant). The command is the
    speed whose steady thrust is the ESC curve's fraction of the maximum, clamped to
    [w_min, w_max]. The speeds are a state vector (:attr:`speeds`), the constants :attr:`params`.
    """

    __slots__ = ("speeds", "params")

    def __init__(self, vehicle: VehicleConfig, curve: ThrustCurve, dt: float, initial_speed_rad_s: float):
        w_max, w_min = vehicle.max_rotor_speed_rad_s, vehicle.min_rotor_speed_rad_s
        self.params = state_vector(
            (
                math.exp(-dt / vehicle.motor_time_constant_s),
                w_max,
                w_min,
                vehicle.thrust_coefficient_n_s2,
                1.0 - curve.expo,
                curve.expo,
            )
        )
        w0 = min(max(float(initial_speed_rad_s), w_min), w_max)
        self.speeds = state_vector((w0, w0, w0, w0))

    @property
    def speeds_rad_s(self) -> tuple[float, float, float, float]:
        return floats(self.speeds, 0, 4)

    def commanded_speed(self, actuator: float) -> float:
        """Steady rotor speed (rad/s) an actuator value settles at."""
        return commanded_speed(self.params, actuator)

    def step(self, actuators) -> None:
        """Advance the rotor speeds over one step with the actuator values held."""
        a1, a2, a3, a4 = actuators
        motors_step(self.speeds, self.params, a1, a2, a3, a4)

    def spin_down(self) -> None:
        """One step with the motors disarmed: each rotor coasts toward rest with the same lag."""
        motors_spin_down(self.speeds, self.params)

    @property
    def thrusts_n(self) -> tuple[float, float, float, float]:
        kf = float(self.params[KF])
        w1, w2, w3, w4 = self.speeds_rad_s
        return (kf * w1 * w1, kf * w2 * w2, kf * w3 * w3, kf * w4 * w4)
