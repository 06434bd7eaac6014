"""Super-twisting wind-force observer (docs/method.md#observer, paper eqs. 38-47, Table III).

One class serves every consumer: the ``sta-observer`` and ``pid-observer`` controllers,
the companion app (always-live estimate for the wind alarm) and ``replay`` of flight
logs. It is Levant's second-order robust exact differentiator with a known input,
applied per horizontal axis to a signal ``y`` whose dynamics are ``y' = U + b``:

    z0' = v0 + U,   v0 = -a0 |z0 - y|^(2/3) sgn(z0 - y) + z1
    z1' = v1,       v1 = -a1 |z1 - v0|^(1/2) sgn(z1 - v0) + z2
    z2' = -a2 sgn(z2 - v1)

so that z1 -> b = F/m and z2 -> b' in finite time when |b''| <= L.

The paper writes it on the sliding variable sigma = v - v_ref with U = a_thr - a_ref. Here
it runs on the measured velocity, y = v, with U = a_thr: since sigma - v = -v_ref and
d(-v_ref)/dt = -a_ref exactly, the two are the same observer in continuous time, but the
velocity form needs no reference (so ``pid-observer`` and ``replay`` use it unchanged)
and keeps a_ref's extra measurement noise out of U.

Discretisation (docs/method.md#observer): the Livne-Levant update, i.e. the z0 step
gets the extra dt^2/2 z2 term, which restores the O(dt^2) accuracy of z1 that plain
explicit Euler degrades to O(dt); the known input is integrated over the step with the
trapezoid rule. ``sgn`` (not sat) is kept: sat biases the estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stwind_companion.control.jit import kernel, state_vector
from stwind_companion.control.smc import sign, signed_power

# SuperTwistingDifferentiator's state vector
_Z0, Z1, _Z2, _Y_PREV, _U_PREV, _INITIALISED = range(6)


@kernel
def differentiator_update(par, st, measured: float, known_input: float, dt: float) -> float:
    """:meth:`SuperTwistingDifferentiator.update` on its parameters (a0, a1, a2) and state vector."""
    if st[_INITIALISED] == 0.0 or dt <= 0.0:
        if st[_INITIALISED] == 0.0:
            st[_Z0] = measured
            st[_INITIALISED] = 1.0
        st[_Y_PREV], st[_U_PREV] = measured, known_input
        return st[Z1]
    z1, z2 = st[Z1], st[_Z2]
    e = st[_Z0] - st[_Y_PREV]
    v0 = -par[0] * signed_power(e, 2.0 / 3.0) + z1
    d1 = z1 - v0
    v1 = -par[1] * math.copysign(math.sqrt(abs(d1)), d1) + z2
    u = 0.5 * (st[_U_PREV] + known_input)
    st[_Z0] += dt * (v0 + u) + 0.5 * dt * dt * z2  # Livne-Levant term
    st[Z1] = z1 + dt * v1
    st[_Z2] = z2 - dt * par[2] * sign(z2 - v1)
    st[_Y_PREV], st[_U_PREV] = measured, known_input
    return st[Z1]


class SuperTwistingDifferentiator:
    """Scalar second-order differentiator with known input (the observer of one axis)."""

    __slots__ = ("a0", "a1", "a2", "params", "state")

    def __init__(self, gains: tuple[float, float, float]):
        self.a0, self.a1, self.a2 = (float(g) for g in gains)
        self.params = state_vector((self.a0, self.a1, self.a2))
        self.state = state_vector((0.0,) * 6)
        self.reset()

    def reset(self, disturbance: float = 0.0) -> None:
        """Restart; the next update initialises z0 on its measurement."""
        st = self.state
        st[_Z0] = st[_Z2] = st[_Y_PREV] = st[_U_PREV] = st[_INITIALISED] = 0.0
        st[Z1] = float(disturbance)

    @property
    def z0(self) -> float:
        """The estimate of y."""
        return float(self.state[_Z0])

    @property
    def z1(self) -> float:
        """The estimate of the disturbance b."""
        return float(self.state[Z1])

    @property
    def z2(self) -> float:
        """The estimate of b'."""
        return float(self.state[_Z2])

    def update(self, measured: float, known_input: float, dt: float) -> float:
        """Advance from the previous sample to this one; returns z1 (the disturbance b).

        ``measured`` is y and ``known_input`` is U, both at the current sample. The step
        is corrected by the previous sample's error (explicit scheme) and integrates U
        over the step with the trapezoid rule.
        """
        return differentiator_update(self.params, self.state, measured, known_input, dt)


@dataclass(frozen=True, slots=True)
class WindEstimate:
    """Horizontal wind force estimate, NED, N."""

    force_n: tuple[float, float]
    accel_m_s2: tuple[float, float]

    @property
    def magnitude_n(self) -> float:
        return math.hypot(*self.force_n)


class WindObserver:
    """Wind-force observer on the x and y axes: F_hat_i = m z1_i.

    Feed it each cycle with the measured NED velocity and the horizontal acceleration
    the thrust produces, a_thr = -(T/m) (R e3)_xy, computed from the measured attitude
    and the thrust actually applied (see :func:`thrust_acceleration_xy`).
    """

    def __init__(
        self,
        mass_kg: float,
        gains_x: tuple[float, float, float],
        gains_y: tuple[float, float, float],
        deadband_n: float,
    ):
        self.mass_kg = float(mass_kg)
        self.deadband_n = float(deadband_n)
        self._x = SuperTwistingDifferentiator(gains_x)
        self._y = SuperTwistingDifferentiator(gains_y)

    @classmethod
    def from_config(cls, config) -> WindObserver:
        """Build from a loaded :class:`~stwind_companion.config.Config`."""
        obs = config.controller.observer
        return cls(config.vehicle.mass_kg, obs.gains_x, obs.gains_y, obs.deadband_n)

    def reset(self, disturbance_accel_xy: tuple[float, float] = (0.0, 0.0)) -> None:
        """Restart, with z1 at ``disturbance_accel_xy`` (m/s^2) where it is already known."""
        self._x.reset(disturbance_accel_xy[0])
        self._y.reset(disturbance_accel_xy[1])

    def update(self, velocity_xy: tuple[float, float], thrust_accel_xy: tuple[float, float], dt: float) -> None:
        self._x.update(velocity_xy[0], thrust_accel_xy[0], dt)
        self._y.update(velocity_xy[1], thrust_accel_xy[1], dt)

    @property
    def disturbance_accel_m_s2(self) -> tuple[float, float]:
        """z1 of each axis: b = F/m in m/s^2."""
        return (self._x.z1, self._y.z1)

    @property
    def wind_force_estimate_n(self) -> tuple[float, float]:
        """F_hat = m z1 (N, NED), always the raw estimate (logged and published)."""
        return (self.mass_kg * self._x.z1, self.mass_kg * self._y.z1)

    @property
    def compensation_accel_m_s2(self) -> tuple[float, float]:
        """z1 as fed to a control law: zero on an axis where |F_hat_i| <= deadband (paper V.B)."""
        return deadband_compensation(self.mass_kg, self.deadband_n, self._x.z1, self._y.z1)

    @property
    def axes(self) -> tuple[SuperTwistingDifferentiator, SuperTwistingDifferentiator]:
        """The differentiators of x and y."""
        return self._x, self._y

    def estimate(self) -> WindEstimate:
        return WindEstimate(self.wind_force_estimate_n, self.disturbance_accel_m_s2)


@kernel
def deadband_compensation(mass_kg: float, deadband_n: float, z1_x: float, z1_y: float) -> tuple[float, float]:
    """:attr:`WindObserver.compensation_accel_m_s2` from the z1 of each axis."""
    return (z1_x if abs(mass_kg * z1_x) > deadband_n else 0.0), (z1_y if abs(mass_kg * z1_y) > deadband_n else 0.0)


@kernel
def thrust_acceleration_xy(
    thrust_n: float, mass_kg: float, roll: float, pitch: float, yaw: float
) -> tuple[float, float]:
    """a_thr = -(T/m) (R e3)_xy: the horizontal acceleration a collective thrust T produces."""
    cr, sr = math.cos(roll), math.sin(roll)
    sp = math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    k = -thrust_n / mass_kg
    return (k * (cr * sp * cy + sr * sy), k * (cr * sp * sy - sr * cy))
