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
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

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
    [alpha_min, alpha_max]; mu above the sampled STA's accuracy.
    """

    __slots__ = ("omega", "eta", "epsilon", "mu", "alpha_min", "alpha_max", "alpha_initial", "alpha")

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
        self.alpha = alpha_initial

    def reset(self) -> None:
        self.alpha = self.alpha_initial

    @property
    def k1(self) -> float:
        return self.alpha

    @property
    def k2(self) -> float:
        return 2.0 * self.epsilon * self.alpha

    def advance(self, sigma: float, dt: float) -> None:
        rate = self.omega * sign(abs(sigma) - self.mu) if self.alpha > self.alpha_min else self.eta
        self.alpha = min(self.alpha_max, max(self.alpha_min, self.alpha + rate * dt))


class SlidingModeAxis:
    """The paper's sliding-mode laws on one axis (see the module docstring)."""

    __slots__ = ("slope", "k1", "p1", "k2", "p2", "eps", "adaptive", "integral", "_sigma", "_magnitude", "_switched")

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
        self.slope, self.k1, self.p1, self.k2, self.p2, self.eps = slope, k1, p1, k2, p2, eps
        self.adaptive = adaptive
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        # sigma, |sigma| and sw(sigma) of the last command(), which advance() integrates
        self._sigma = self._magnitude = self._switched = 0.0
        if self.adaptive is not None:
            self.adaptive.reset()

    @property
    def sigma(self) -> float:
        return self._sigma

    def command(self, e_p: float, e_v: float, a_r: float, comp: float) -> float:
        sigma = e_v + self.slope * e_p
        mag, sw = abs(sigma), switch(sigma, self.eps)  # sw(0) = 0: no term at sigma = 0
        self._sigma, self._magnitude, self._switched = sigma, mag, sw
        k1 = self.k1 if self.adaptive is None else self.adaptive.k1
        return a_r - self.slope * e_v - comp - k1 * mag**self.p1 * sw - self.integral

    def initialise(self, a_now: float, e_p: float, e_v: float, a_r: float, comp: float) -> None:
        """Restart with the integral that makes this sample's command ``a_now`` (what the
        vehicle is already doing), so engaging causes no step."""
        self.reset()
        self.integral = self.command(e_p, e_v, a_r, comp) - a_now

    def advance(self, dt: float, frozen: bool) -> None:
        sigma = self._sigma
        k2 = self.k2 if self.adaptive is None else self.adaptive.k2
        if not frozen and sigma != 0.0:
            self.integral += dt * k2 * self._magnitude**self.p2 * self._switched
        if self.adaptive is not None and not frozen:  # no gain wind-up while saturated either
            self.adaptive.advance(sigma, dt)


class PidAxis:
    """AC_PosControl on one axis: position P -> velocity PID with feed-forward -> accel.

    v_target = v_r - pos_p e_p; a_cmd = a_r + vel_p e + vel_i INT e + vel_d e' with
    e = v_target - v, the D term low-pass filtered, the integral clamped to +-imax.
    """

    __slots__ = (
        "pos_p",
        "vel_p",
        "vel_i",
        "vel_d",
        "imax",
        "filter_hz",
        "integral",
        "_err",
        "_err_prev",
        "_deriv",
        "_has_prev",
    )

    def __init__(self, pos_p: float, vel_p: float, vel_i: float, vel_d: float, imax: float, filter_hz: float):
        self.pos_p, self.vel_p, self.vel_i, self.vel_d = pos_p, vel_p, vel_i, vel_d
        self.imax, self.filter_hz = imax, filter_hz
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        self._err = 0.0
        self._err_prev = 0.0
        self._deriv = 0.0
        self._has_prev = False

    @property
    def sigma(self) -> float:
        """The velocity error (the PID's counterpart of a sliding variable), for logs."""
        return self._err

    def command(self, e_p: float, e_v: float, a_r: float, comp: float) -> float:
        err = -e_v - self.pos_p * e_p
        self._err = err
        return a_r - comp + self.vel_p * err + self.integral + self.vel_d * self._deriv

    def initialise(self, a_now: float, e_p: float, e_v: float, a_r: float, comp: float) -> None:
        """Restart with the integral (within +-imax) that makes this sample's command
        ``a_now``; the derivative starts from this error, so it does not kick."""
        self.reset()
        self.integral = min(self.imax, max(-self.imax, a_now - self.command(e_p, e_v, a_r, comp)))
        self._err_prev, self._has_prev = self._err, True

    def advance(self, dt: float, frozen: bool) -> None:
        err = self._err
        if self._has_prev and dt > 0.0:
            alpha = 1.0 - math.exp(-2.0 * math.pi * self.filter_hz * dt)
            self._deriv += alpha * ((err - self._err_prev) / dt - self._deriv)
        self._err_prev, self._has_prev = err, True
        if not frozen:
            self.integral = min(self.imax, max(-self.imax, self.integral + self.vel_i * err * dt))
