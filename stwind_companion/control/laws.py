"""Per-axis outer-loop laws: each turns tracking errors into an acceleration command.

Every law implements :class:`Law` (structurally: no base class), so every axis of every
controller is driven the same way:

    a_cmd = law.command(e_p, e_v, a_r, comp)   # no state change
    law.advance(dt, frozen)                    # integrate (skipped while saturated)
    law.initialise(a_now, e_p, e_v, a_r, comp) # bumpless start: command() == a_now

with e_p = p - p_r, e_v = v - v_r (NED, per axis), a_r the reference acceleration and
``comp`` the disturbance acceleration to cancel (the observer's z1, or 0).

:class:`SlidingModeAxis` covers both the paper's laws with one formula on the sliding
variable sigma = e_v + c e_p:

    a_cmd = a_r - c e_v - comp - k1 |sigma|^p1 sw(sigma) - INT k2 |sigma|^p2 sw(sigma) dt

- p1 = 2/3, p2 = 1/3, c = Kp: the smooth second-order sliding mode of docs/method.md#horizontal-law
  (paper eqs. 48-49), with v_ref = v_r - Kp e_p, a_ref = a_r - Kp e_v, sigma = v - v_ref;
- p1 = 1/2, p2 = 0, c = lambda_z: the super-twisting altitude law of docs/method.md#altitude-law (paper
  eqs. 19-29). In the paper's variables e_z = z_r - z and s_z = e_z' + lambda_z e_z =
  -sigma, and T = m/(c phi c theta) (g - z_r'' - lambda_z e_z' - K1 ... - K2 ...) is
  exactly a_cmd_z = g - T c phi c theta / m with the formula above.

sw(x) is sgn(x), or sat(x/eps) with a boundary layer eps > 0 (paper eq. 54).
With an :class:`AdaptiveGains` attached, k1 = alpha(t) and k2 = 2 eps alpha(t) follow
the Shtessel-Taleb-Plestan adaptation (``adaptive-sta``).

:class:`PidAxis` is the ArduCopter AC_PosControl cascade on one axis (``pid``, docs/method.md#baselines).

The built-in laws keep their parameters and state in vectors and do their arithmetic in
kernels (:mod:`stwind_companion.control.jit`): the methods call them, and so does the
controller's compiled cycle, which runs all three axes in one call where numba is
installed (:func:`law_command`, :func:`law_advance`).
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

from stwind_companion.control.jit import kernel, state_vector
from stwind_companion.control.smc import sign, switch


@runtime_checkable
class Law(Protocol):
    """One axis of the outer loop: tracking errors in, an acceleration command out.

    The extension point for a new control law (docs/architecture.md#extension-points):
    a class with these members is a law; :class:`~stwind_companion.control.controllers.OuterLoopController`
    drives three of them (x north, y east, z down; NED), and a
    :class:`~stwind_companion.control.controllers.ControllerRecipe` names the three.

    Inputs, per axis and per telemetry sample (SI):

    - ``e_p = p - p_r`` (m) and ``e_v = v - v_r`` (m/s): the position and velocity errors
      (of the latency-predicted state where latency compensation is on);
    - ``a_r`` (m/s^2): the reference acceleration, the feed-forward;
    - ``comp`` (m/s^2): the disturbance acceleration to cancel: the wind observer's z1 on
      x and y for the ``*-observer`` controllers, else 0 (and always 0 on z);
    - ``dt`` (s): vehicle time since the previous sample, 0 across a gap (nothing to
      integrate); ``frozen``: the tilt or thrust limit cut this sample's command.

    Output: :meth:`command`'s acceleration (m/s^2, NED, gravity not included: on z the
    controller makes T = m (g - a_z) / (cos phi cos theta)), before the limits.

    Each sample the controller calls :meth:`command` once, then :meth:`advance` once;
    :meth:`initialise` replaces :meth:`reset` where the vehicle's state is known.
    """

    @property
    def sigma(self) -> float:
        """The law's sliding variable (or its counterpart, m/s) from the last :meth:`command`, for the logs."""
        ...

    def reset(self) -> None:
        """Forget every integral and filter: the next command starts afresh."""
        ...

    def command(self, e_p: float, e_v: float, a_r: float, comp: float) -> float:
        """The acceleration command (m/s^2) for this sample; no state change but :attr:`sigma`."""
        ...

    def initialise(self, a_now: float, e_p: float, e_v: float, a_r: float, comp: float) -> None:
        """Bumpless start: reset, then set the integral so that ``command(e_p, e_v, a_r, comp)``
        returns ``a_now`` (m/s^2), the acceleration the vehicle is already flying (as far
        as an integral limit, where the law has one, allows)."""
        ...

    def advance(self, dt: float, frozen: bool) -> None:
        """Integrate over ``dt`` (s) after this sample's :meth:`command`; integrators hold
        while ``frozen`` (anti-windup)."""
        ...


class AdaptiveGains:
    """alpha' = omega sgn(|sigma| - mu) if alpha > alpha_m else eta; beta = 2 eps alpha.

    Shtessel, Taleb, Plestan, Automatica 48(5), 2012; alpha clamped to
    [alpha_min, alpha_max]; mu above the sampled STA's accuracy. The parameters; alpha
    itself is part of the law's state (:attr:`SlidingModeAxis.alpha`).
    """

    __slots__ = ("omega", "eta", "epsilon", "mu", "alpha_min", "alpha_max", "alpha_initial")

    def __init__(
        self,
        omega: float,
        eta: float,
        epsilon: float,
        mu: float,
        alpha_min: float,
        alpha_max: float,
        alpha_initial: float,
    ):
        self.omega, self.eta, self.epsilon, self.mu = omega, eta, epsilon, mu
        self.alpha_min, self.alpha_max, self.alpha_initial = alpha_min, alpha_max, alpha_initial


SLIDING_KIND, PID_KIND = 0.0, 1.0
"""The built-in laws' codes, the first entry of their parameter vectors."""

SIGMA = 1
"""Where a built-in law's state vector holds its :attr:`~Law.sigma`."""

# SlidingModeAxis: parameter vector, then state vector
_SLOPE, _K1, _P1, _K2, _P2, _EPS, _ADAPTIVE, _OMEGA, _ETA, _EPSILON, _MU, _ALPHA_MIN, _ALPHA_MAX, _ALPHA_0 = range(
    1, 15
)
_INTEGRAL, _SIGMA, _MAGNITUDE, _SWITCHED, _ALPHA = range(5)
assert _SIGMA == SIGMA


@kernel
def sliding_command(par, st, e_p: float, e_v: float, a_r: float, comp: float) -> float:
    """:meth:`SlidingModeAxis.command` on its vectors."""
    slope = par[_SLOPE]
    sigma = e_v + slope * e_p
    mag, sw = abs(sigma), switch(sigma, par[_EPS])  # sw(0) = 0: no term at sigma = 0
    # sigma, |sigma| and sw(sigma), which advance integrates
    st[_SIGMA], st[_MAGNITUDE], st[_SWITCHED] = sigma, mag, sw
    k1 = par[_K1] if par[_ADAPTIVE] == 0.0 else st[_ALPHA]
    return a_r - slope * e_v - comp - k1 * mag ** par[_P1] * sw - st[_INTEGRAL]


@kernel
def sliding_advance(par, st, dt: float, frozen: bool) -> None:
    """:meth:`SlidingModeAxis.advance` on its vectors."""
    sigma = st[_SIGMA]
    adaptive = par[_ADAPTIVE] != 0.0
    k2 = par[_K2] if not adaptive else 2.0 * par[_EPSILON] * st[_ALPHA]
    if not frozen and sigma != 0.0:
        st[_INTEGRAL] += dt * k2 * st[_MAGNITUDE] ** par[_P2] * st[_SWITCHED]
    if adaptive and not frozen:  # no gain wind-up while saturated either
        alpha = st[_ALPHA]
        rate = par[_OMEGA] * sign(abs(sigma) - par[_MU]) if alpha > par[_ALPHA_MIN] else par[_ETA]
        st[_ALPHA] = min(par[_ALPHA_MAX], max(par[_ALPHA_MIN], alpha + rate * dt))


class SlidingModeAxis:
    """The paper's sliding-mode laws on one axis (see the module docstring)."""

    __slots__ = ("params", "state")

    def __init__(
        self,
        slope: float,
        k1: float,
        p1: float,
        k2: float,
        p2: float,
        eps: float,
        adaptive: AdaptiveGains | None = None,
    ):
        a = adaptive if adaptive is not None else AdaptiveGains(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.params = state_vector(
            (SLIDING_KIND, slope, k1, p1, k2, p2, eps, float(adaptive is not None))
            + (a.omega, a.eta, a.epsilon, a.mu, a.alpha_min, a.alpha_max, a.alpha_initial)
        )
        self.state = state_vector((0.0,) * 5)
        self.reset()

    def reset(self) -> None:
        st = self.state
        st[_INTEGRAL] = st[_SIGMA] = st[_MAGNITUDE] = st[_SWITCHED] = 0.0
        st[_ALPHA] = self.params[_ALPHA_0]

    @property
    def sigma(self) -> float:
        return float(self.state[_SIGMA])

    @property
    def integral(self) -> float:
        """INT k2 |sigma|^p2 sw(sigma) dt (m/s^2)."""
        return float(self.state[_INTEGRAL])

    @property
    def alpha(self) -> float:
        """The adaptive gain alpha(t) (k1 = alpha, k2 = 2 eps alpha); alpha_initial while not adaptive."""
        return float(self.state[_ALPHA])

    def command(self, e_p: float, e_v: float, a_r: float, comp: float) -> float:
        return sliding_command(self.params, self.state, e_p, e_v, a_r, comp)

    def initialise(self, a_now: float, e_p: float, e_v: float, a_r: float, comp: float) -> None:
        """Restart with the integral that makes this sample's command ``a_now`` (what the
        vehicle is already doing), so engaging causes no step."""
        self.reset()
        self.state[_INTEGRAL] = self.command(e_p, e_v, a_r, comp) - a_now

    def advance(self, dt: float, frozen: bool) -> None:
        sliding_advance(self.params, self.state, dt, frozen)


# PidAxis: parameter vector, then state vector (_INTEGRAL first, as above)
_POS_P, _VEL_P, _VEL_I, _VEL_D, _IMAX, _FILTER_HZ = range(1, 7)
_ERR, _ERR_PREV, _DERIV, _HAS_PREV = range(1, 5)
assert _ERR == SIGMA


@kernel
def pid_command(par, st, e_p: float, e_v: float, a_r: float, comp: float) -> float:
    """:meth:`PidAxis.command` on its vectors."""
    err = -e_v - par[_POS_P] * e_p
    st[_ERR] = err
    return a_r - comp + par[_VEL_P] * err + st[_INTEGRAL] + par[_VEL_D] * st[_DERIV]


@kernel
def pid_advance(par, st, dt: float, frozen: bool) -> None:
    """:meth:`PidAxis.advance` on its vectors."""
    err = st[_ERR]
    if st[_HAS_PREV] != 0.0 and dt > 0.0:
        alpha = 1.0 - math.exp(-2.0 * math.pi * par[_FILTER_HZ] * dt)
        st[_DERIV] += alpha * ((err - st[_ERR_PREV]) / dt - st[_DERIV])
    st[_ERR_PREV], st[_HAS_PREV] = err, 1.0
    if not frozen:
        imax = par[_IMAX]
        st[_INTEGRAL] = min(imax, max(-imax, st[_INTEGRAL] + par[_VEL_I] * err * dt))


class PidAxis:
    """AC_PosControl on one axis: position P -> velocity PID with feed-forward -> accel.

    v_target = v_r - pos_p e_p; a_cmd = a_r + vel_p e + vel_i INT e + vel_d e' with
    e = v_target - v, the D term low-pass filtered, the integral clamped to +-imax.
    """

    __slots__ = ("pos_p", "vel_p", "vel_i", "vel_d", "imax", "filter_hz", "params", "state")

    def __init__(self, pos_p: float, vel_p: float, vel_i: float, vel_d: float, imax: float, filter_hz: float):
        self.pos_p, self.vel_p, self.vel_i, self.vel_d = pos_p, vel_p, vel_i, vel_d
        self.imax, self.filter_hz = imax, filter_hz
        self.params = state_vector((PID_KIND, pos_p, vel_p, vel_i, vel_d, imax, filter_hz))
        self.state = state_vector((0.0,) * 5)

    def reset(self) -> None:
        for i in range(len(self.state)):
            self.state[i] = 0.0

    @property
    def sigma(self) -> float:
        """The velocity error (the PID's counterpart of a sliding variable), for logs."""
        return float(self.state[_ERR])

    @property
    def integral(self) -> float:
        """vel_i INT e dt (m/s^2), within +-imax."""
        return float(self.state[_INTEGRAL])

    @integral.setter
    def integral(self, value: float) -> None:
        self.state[_INTEGRAL] = value

    def command(self, e_p: float, e_v: float, a_r: float, comp: float) -> float:
        return pid_command(self.params, self.state, e_p, e_v, a_r, comp)

    def initialise(self, a_now: float, e_p: float, e_v: float, a_r: float, comp: float) -> None:
        """Restart with the integral (within +-imax) that makes this sample's command
        ``a_now``; the derivative starts from this error, so it does not kick."""
        self.reset()
        st = self.state
        st[_INTEGRAL] = min(self.imax, max(-self.imax, a_now - self.command(e_p, e_v, a_r, comp)))
        st[_ERR_PREV], st[_HAS_PREV] = st[_ERR], 1.0

    def advance(self, dt: float, frozen: bool) -> None:
        pid_advance(self.params, self.state, dt, frozen)


BUILT_IN_LAWS = (SlidingModeAxis, PidAxis)
"""The laws whose vectors :func:`law_command` and :func:`law_advance` step."""


@kernel
def law_command(par, st, e_p: float, e_v: float, a_r: float, comp: float) -> float:
    """The command of the built-in law whose vectors these are."""
    if par[0] == SLIDING_KIND:
        return sliding_command(par, st, e_p, e_v, a_r, comp)
    return pid_command(par, st, e_p, e_v, a_r, comp)


@kernel
def law_advance(par, st, dt: float, frozen: bool) -> None:
    """The advance of the built-in law whose vectors these are."""
    if par[0] == SLIDING_KIND:
        sliding_advance(par, st, dt, frozen)
    else:
        pid_advance(par, st, dt, frozen)
