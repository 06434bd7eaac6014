"""The outer-loop controllers, all one mechanism (docs/method.md#horizontal-law, docs/method.md#baselines).

:class:`OuterLoopController` composes three per-axis laws (:class:`~.laws.Law`), an optional
:class:`~stwind_companion.control.observer.WindObserver` and the acceleration-to-attitude
mapping of docs/method.md#tilt-limit. The five named controllers (each a
:class:`ControllerRecipe` in :data:`CONTROLLERS`) differ only in which laws they use and
whether the observer's estimate is fed to the horizontal laws:

| name           | x, y laws                  | z law              | observer used |
|----------------|----------------------------|--------------------|---------------|
| ``sta-observer`` | smooth 2-SMC             | STA                | yes           |
| ``sta``        | smooth 2-SMC, z1_used = 0  | STA                | no            |
| ``adaptive-sta`` | adaptive STA             | adaptive STA       | no            |
| ``pid``        | AC_PosControl cascade      | AC_PosControl      | no            |
| ``pid-observer`` | AC_PosControl cascade    | AC_PosControl      | yes           |

Every command is finite and inside ``limits`` for any finite state: the thrust is
clamped to [thrust_min_n, thrust_max_n] and the horizontal command is scaled so the
commanded tilt never exceeds angle_max; integrators are frozen while the
command saturates (anti-windup).
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from stwind_companion.control.jit import kernel, state_vector, table
from stwind_companion.control.laws import (
    BUILT_IN_LAWS,
    SIGMA,
    AdaptiveGains,
    Law,
    PidAxis,
    SlidingModeAxis,
    law_advance,
    law_command,
)
from stwind_companion.control.observer import (
    Z1,
    SuperTwistingDifferentiator,
    WindObserver,
    deadband_compensation,
    differentiator_update,
    thrust_acceleration_xy,
)
from stwind_companion.control.types import (
    MAX_GAP_S,
    MIN_THRUST_COSINE,
    AttitudeThrustCommand,
    Reference,
    VehicleState,
    all_finite,
)
from stwind_companion.frames import GRAVITY_M_S2
from stwind_companion.registry import Registry

PREDICTION_STEP_S = 0.005
"""Integration step of the latency prediction (s)."""


@kernel
def thrust_axis_xy(
    a_x: float, a_y: float, thrust_n: float, mass_kg: float, sin_angle_max: float
) -> tuple[float, float, bool]:
    """u = -m a_h / T, the horizontal part of the commanded thrust axis R e3 (paper eqs.
    35, 50 in NED), its norm bounded by sin(angle_max) by scaling the vector, not by
    clipping an axis (docs/method.md#tilt-limit). Returns (u_x, u_y, saturated)."""
    k = -mass_kg / thrust_n
    u_x, u_y = k * a_x, k * a_y
    norm = math.sqrt(u_x * u_x + u_y * u_y)  # not hypot: numba's and Python's differ in the last bit
    saturated = norm > sin_angle_max
    if saturated:
        s = sin_angle_max / norm
        u_x, u_y = u_x * s, u_y * s
    return u_x, u_y, saturated


@kernel
def attitude_from_thrust_axis(u_x: float, u_y: float, yaw: float) -> tuple[float, float]:
    """(roll_r, pitch_r) whose thrust axis has horizontal part (u_x, u_y) at ``yaw``:
    phi_r = asin(S psi u_x - C psi u_y), theta_r = asin((C psi u_x + S psi u_y) / C phi_r)."""
    c, s = math.cos(yaw), math.sin(yaw)
    roll = math.asin(_unit_clamp(s * u_x - c * u_y))
    pitch = math.asin(_unit_clamp((c * u_x + s * u_y) / math.cos(roll)))
    return roll, pitch


@kernel
def _unit_clamp(x: float) -> float:
    """x clamped to [-1, 1] (asin's and acos's domain against rounding)."""
    return -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)


def tilt_limited_attitude(
    a_x: float, a_y: float, thrust_n: float, mass_kg: float, yaw: float, sin_angle_max: float
) -> tuple[float, float, bool]:
    """Horizontal acceleration -> (roll_r, pitch_r, saturated) under the tilt limit."""
    u_x, u_y, saturated = thrust_axis_xy(a_x, a_y, thrust_n, mass_kg, sin_angle_max)
    return (*attitude_from_thrust_axis(u_x, u_y, yaw), saturated)


@kernel
def limit_axis_step(
    u_prev: tuple[float, float], u: tuple[float, float], max_angle_rad: float
) -> tuple[float, float, bool]:
    """Turn the thrust axis from ``u_prev`` towards ``u`` (horizontal parts of unit
    vectors, upper hemisphere) by at most ``max_angle_rad``: (u_x, u_y, limited)."""
    x0, y0 = u_prev
    x1, y1 = u
    z0 = math.sqrt(max(0.0, 1.0 - x0 * x0 - y0 * y0))
    z1 = math.sqrt(max(0.0, 1.0 - x1 * x1 - y1 * y1))
    angle = math.acos(_unit_clamp(x0 * x1 + y0 * y1 + z0 * z1))
    if angle <= max_angle_rad:
        return x1, y1, False
    # slerp from u_prev's axis towards u's by max_angle
    s = math.sin(angle)
    w0, w1 = math.sin(angle - max_angle_rad) / s, math.sin(max_angle_rad) / s
    return w0 * x0 + w1 * x1, w0 * y0 + w1 * y1, True


# the controller's parameter vector, then its state vector
(
    _MASS,
    _THRUST_MIN,
    _THRUST_MAX,
    _SIN_ANGLE_MAX,
    _TILT_RATE_MAX,
    _THRUST_RATE_MAX,
    _DEADBAND,
    _OBSERVED,
    _COMPENSATED,
) = range(9)
_LAST_THRUST, _AXIS_X, _AXIS_Y, _HAS_AXIS = range(4)


@kernel
def shape_thrust(par, st, a_z: float, roll_m: float, pitch_m: float, dt_shape: float) -> tuple[float, bool]:
    """a_z command -> T = m (g - a_z) / (c phi c theta) on the measured angles (paper eqs.
    19-29), clamped to the limits and to the thrust rate: (thrust N, saturated)."""
    cc = max(MIN_THRUST_COSINE, math.cos(roll_m) * math.cos(pitch_m))
    thrust_raw = par[_MASS] * (GRAVITY_M_S2 - a_z) / cc
    thrust = min(par[_THRUST_MAX], max(par[_THRUST_MIN], thrust_raw))
    if st[_HAS_AXIS] != 0.0:
        last, step = st[_LAST_THRUST], par[_THRUST_RATE_MAX] * dt_shape
        thrust = min(last + step, max(last - step, thrust))
    return thrust, thrust != thrust_raw


@kernel
def shape_axis(par, st, a_x: float, a_y: float, thrust: float, yaw_r: float, dt_shape: float):
    """Horizontal command (paper eqs. 38-50) -> the tilt-limited, rate-limited thrust axis
    -> (roll_r, pitch_r, saturated); the axis and ``thrust`` are kept for the next cycle."""
    u_x, u_y, saturated = thrust_axis_xy(a_x, a_y, thrust, par[_MASS], par[_SIN_ANGLE_MAX])
    if st[_HAS_AXIS] != 0.0:
        u_x, u_y, rate_limited = limit_axis_step((st[_AXIS_X], st[_AXIS_Y]), (u_x, u_y), par[_TILT_RATE_MAX] * dt_shape)
        saturated = saturated or rate_limited
    st[_AXIS_X], st[_AXIS_Y], st[_HAS_AXIS], st[_LAST_THRUST] = u_x, u_y, 1.0, thrust
    roll_r, pitch_r = attitude_from_thrust_axis(u_x, u_y, yaw_r)
    return roll_r, pitch_r, saturated


@kernel
def built_in_cycle(
    params, states,
    e_px: float, e_py: float, e_pz: float, e_vx: float, e_vy: float, e_vz: float,
    a_rx: float, a_ry: float, a_rz: float, vx: float, vy: float,
    roll_m: float, pitch_m: float, yaw_m: float, yaw_r: float, dt_int: float, dt_shape: float,
):  # fmt: skip
    """:meth:`OuterLoopController._cycle` for three built-in laws, on the parameter and
    state vectors of the x, y, z laws, the observer's x, y axes and the controller (the
    rows of ``params`` and ``states``): one call (compiled where numba is installed)
    instead of a dozen. (Without an observer its rows are zeros: F_hat = (0, 0).)"""
    xp, yp, zp, ox_par, oy_par, par = params[0], params[1], params[2], params[3], params[4], params[5]
    xs, ys, zs, ox_state, oy_state, st = states[0], states[1], states[2], states[3], states[4], states[5]
    comp_x = comp_y = 0.0
    if par[_OBSERVED] != 0.0:
        a_thr_x, a_thr_y = thrust_acceleration_xy(st[_LAST_THRUST], par[_MASS], roll_m, pitch_m, yaw_m)
        z1_x = differentiator_update(ox_par, ox_state, vx, a_thr_x, dt_int)
        z1_y = differentiator_update(oy_par, oy_state, vy, a_thr_y, dt_int)
        if par[_COMPENSATED] != 0.0:
            comp_x, comp_y = deadband_compensation(par[_MASS], par[_DEADBAND], z1_x, z1_y)
    a_z = law_command(zp, zs, e_pz, e_vz, a_rz, 0.0)
    thrust, thrust_saturated = shape_thrust(par, st, a_z, roll_m, pitch_m, dt_shape)
    a_x = law_command(xp, xs, e_px, e_vx, a_rx, comp_x)
    a_y = law_command(yp, ys, e_py, e_vy, a_ry, comp_y)
    roll_r, pitch_r, tilt_saturated = shape_axis(par, st, a_x, a_y, thrust, yaw_r, dt_shape)
    law_advance(xp, xs, dt_int, tilt_saturated)
    law_advance(yp, ys, dt_int, tilt_saturated)
    law_advance(zp, zs, dt_int, thrust_saturated)
    m = par[_MASS]
    sigmas = xs[SIGMA], ys[SIGMA], zs[SIGMA]
    return roll_r, pitch_r, thrust, tilt_saturated, thrust_saturated, *sigmas, m * ox_state[Z1], m * oy_state[Z1]


class OuterLoopController:
    """Position/velocity tracking -> attitude target and collective thrust."""

    def __init__(
        self,
        name: str,
        config,
        x_law: Law,
        y_law: Law,
        z_law: Law,
        observer: WindObserver | None,
        use_observer: bool,
    ):
        self.name = name
        self.mass_kg = config.vehicle.mass_kg
        limits = config.limits
        self.thrust_min_n = limits.thrust_min_n
        self.thrust_max_n = limits.thrust_max_n
        self.angle_max_rad = limits.angle_max_rad
        self.tilt_rate_max_rad_s = limits.tilt_rate_max_rad_s
        self.thrust_rate_max_n_s = limits.thrust_rate_max_n_s
        self._sin_angle_max = math.sin(self.angle_max_rad)
        self.x_law, self.y_law, self.z_law = x_law, y_law, z_law
        self.observer = observer
        self.use_observer = use_observer and observer is not None
        self.latency_s = 0.0
        """Telemetry-to-actuation delay to compensate (s): the laws act on the state
        predicted this far ahead from the commands already sent (docs/method.md#latency);
        the app sets it to the latency it measures on the link."""
        self.attitude_tc_s = config.controller.attitude_time_constant_s
        self._sent: collections.deque = collections.deque()
        deadband = observer.deadband_n if observer is not None else 0.0
        self._params = state_vector(
            (self.mass_kg, self.thrust_min_n, self.thrust_max_n, self._sin_angle_max, self.tilt_rate_max_rad_s)
            + (self.thrust_rate_max_n_s, deadband, float(observer is not None), float(self.use_observer))
        )
        self._state = state_vector((0.0,) * 4)
        self._tables: tuple | None = None
        """The rows :func:`built_in_cycle` steps (the x, y, z laws', the observer axes' and
        this controller's parameter and state vectors); None where a law is not a built-in
        one (its methods are called instead: :meth:`_cycle`)."""
        laws = (x_law, y_law, z_law)
        if all(type(law) in BUILT_IN_LAWS for law in laws):
            axes = (
                observer.axes if observer is not None else tuple(SuperTwistingDifferentiator((0.0,) * 3) for _ in "xy")
            )
            owners = (*laws, *axes)
            params, param_rows = table([*(o.params for o in owners), self._params])  # type: ignore[attr-defined]
            states, state_rows = table([*(o.state for o in owners), self._state])  # type: ignore[attr-defined]
            for owner, par, st in zip(owners, param_rows, state_rows):
                owner.params, owner.state = par, st  # type: ignore[attr-defined]
            self._params, self._state = param_rows[-1], state_rows[-1]
            self._tables = (params, states)
        self.reset()

    def reset(self) -> None:
        """Forget all integral and observer state; the next update starts afresh (and
        unshaped: prefer :meth:`engage` where the vehicle's state is known)."""
        for law in (self.x_law, self.y_law, self.z_law):
            law.reset()
        if self.observer is not None:
            self.observer.reset()
        self._state[_LAST_THRUST] = self.mass_kg * GRAVITY_M_S2
        self._state[_HAS_AXIS] = 0.0  # no axis yet: the first command is not rate-limited
        self._sent.clear()

    def engage(
        self,
        state: VehicleState,
        ref: Reference,
        thrust_n: float,
        disturbance_accel_xy: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """Bumpless start (docs/method.md#engagement): integrators and observer set so
        that the command for ``state`` is the attitude the vehicle has and ``thrust_n``,
        the thrust it is flying; ``disturbance_accel_xy`` (m/s^2, NED) is the wind
        already estimated, else the observer takes the force that balances the tilt."""
        self.reset()
        if not (state.is_finite() and _reference_finite(ref) and math.isfinite(thrust_n)):
            return
        thrust = min(self.thrust_max_n, max(self.thrust_min_n, thrust_n))
        roll, pitch, yaw = state.roll, state.pitch, state.yaw
        a_thr = thrust_acceleration_xy(thrust, self.mass_kg, roll, pitch, yaw)
        comp = (0.0, 0.0)
        if self.observer is not None:
            known = all(math.isfinite(d) for d in disturbance_accel_xy) and any(disturbance_accel_xy)
            self.observer.reset(disturbance_accel_xy if known else (-a_thr[0], -a_thr[1]))
            if self.use_observer:
                comp = self.observer.compensation_accel_m_s2
        e_p = [p - r for p, r in zip(state.position_ned, ref.position_ned)]
        e_v = [v - r for v, r in zip(state.velocity_ned, ref.velocity_ned)]
        a_r = ref.acceleration_ned
        self.x_law.initialise(a_thr[0], e_p[0], e_v[0], a_r[0], comp[0])
        self.y_law.initialise(a_thr[1], e_p[1], e_v[1], a_r[1], comp[1])
        cc = max(MIN_THRUST_COSINE, math.cos(roll) * math.cos(pitch))
        self.z_law.initialise(GRAVITY_M_S2 - thrust * cc / self.mass_kg, e_p[2], e_v[2], a_r[2], 0.0)
        u_x, u_y, _ = thrust_axis_xy(a_thr[0], a_thr[1], thrust, self.mass_kg, 1.0)
        st = self._state
        st[_LAST_THRUST], st[_AXIS_X], st[_AXIS_Y], st[_HAS_AXIS] = thrust, u_x, u_y, 1.0

    def _remember(self, time_s: float, roll: float, pitch: float, yaw: float, thrust_n: float) -> None:
        """Keep the net acceleration this command asks for (thrust plus the estimated wind),
        for :meth:`predict`, while it can still be in flight to the vehicle."""
        if self.latency_s <= 0.0:
            return
        ax, ay = thrust_acceleration_xy(thrust_n, self.mass_kg, roll, pitch, yaw)
        bx, by = self.observer.disturbance_accel_m_s2 if self.observer is not None else (0.0, 0.0)
        az = GRAVITY_M_S2 - thrust_n * math.cos(roll) * math.cos(pitch) / self.mass_kg
        sent = self._sent
        sent.append((time_s, (ax + bx, ay + by, az)))
        while len(sent) > 2 and sent[1][0] + self.latency_s < time_s - 1.0:
            sent.popleft()

    def predict(
        self, time_s: float, position, velocity, accel_now
    ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Position and velocity at ``time_s + latency_s``, when this cycle's command takes
        effect: the measurement carried forward through the commands sent for earlier
        samples (each acting from its sample time + latency_s), the vehicle's acceleration
        following them from ``accel_now`` (what its measured attitude produces) with the
        attitude loop's time constant."""
        tau = self.latency_s
        sent = self._sent
        while len(sent) > 1 and sent[1][0] + tau <= time_s:
            sent.popleft()  # superseded before the window opened
        p, v, a = list(position), list(velocity), list(accel_now)
        steps = max(1, int(math.ceil(tau / PREDICTION_STEP_S)))
        h = tau / steps
        k = 0
        for n in range(steps):
            s_mid = time_s + (n + 0.5) * h
            while k + 1 < len(sent) and sent[k + 1][0] + tau <= s_mid:
                k += 1
            target = sent[k][1] if sent and sent[k][0] + tau <= s_mid else a
            for i in range(3):
                a_next = a[i] + (target[i] - a[i]) * (1.0 - math.exp(-h / self.attitude_tc_s))
                a_mid = 0.5 * (a[i] + a_next)
                p[i] += h * (v[i] + 0.5 * h * a_mid)
                v[i] += h * a_mid
                a[i] = a_next
        return (p[0], p[1], p[2]), (v[0], v[1], v[2])

    @property
    def wind_force_estimate_n(self) -> tuple[float, float]:
        """Raw observer estimate (N, NED); (0, 0) for a controller without observer."""
        return self.observer.wind_force_estimate_n if self.observer is not None else (0.0, 0.0)

    @property
    def last_thrust_n(self) -> float:
        """The thrust of the last command (N); m g before the first."""
        return float(self._state[_LAST_THRUST])

    def hover_command(self, yaw: float) -> AttitudeThrustCommand:
        """Level attitude at hover thrust: the fallback for unusable input."""
        thrust = min(self.thrust_max_n, max(self.thrust_min_n, self.mass_kg * GRAVITY_M_S2))
        return AttitudeThrustCommand(0.0, 0.0, yaw if math.isfinite(yaw) else 0.0, thrust, {"fallback": 1.0})

    def update(self, state: VehicleState, ref: Reference, dt: float) -> AttitudeThrustCommand:
        """One outer-loop cycle; ``dt`` is the time since the previous sample (s)."""
        if not (math.isfinite(dt) and state.is_finite() and _reference_finite(ref)):
            return self.hover_command(ref.yaw)
        integrate = 0.0 < dt <= MAX_GAP_S
        dt_int = dt if integrate else 0.0
        # the shaping step: a gap counts as MAX_GAP_S at most, a repeated sample as none
        dt_shape = min(max(dt, 0.0), MAX_GAP_S)
        px, py, pz = state.position_ned
        vx, vy, vz = state.velocity_ned
        roll_m, pitch_m, yaw_m = state.roll, state.pitch, state.yaw
        if self.latency_s > 0.0:  # the observer above sees the measurement; the laws the prediction
            last_thrust = self.last_thrust_n
            ax_m, ay_m = thrust_acceleration_xy(last_thrust, self.mass_kg, roll_m, pitch_m, yaw_m)
            bx, by = self.observer.disturbance_accel_m_s2 if self.observer is not None else (0.0, 0.0)
            az_m = GRAVITY_M_S2 - last_thrust * math.cos(roll_m) * math.cos(pitch_m) / self.mass_kg
            (px, py, pz), (vx_p, vy_p, vz_p) = self.predict(
                state.time_s, state.position_ned, state.velocity_ned, (ax_m + bx, ay_m + by, az_m)
            )
        else:
            vx_p, vy_p, vz_p = vx, vy, vz
        rx, ry, rz = ref.position_ned
        rvx, rvy, rvz = ref.velocity_ned
        rax, ray, raz = ref.acceleration_ned
        errors = (px - rx, py - ry, pz - rz, vx_p - rvx, vy_p - rvy, vz_p - rvz)
        measured = (rax, ray, raz, vx, vy, roll_m, pitch_m, yaw_m, ref.yaw, dt_int, dt_shape)
        if self._tables is not None:
            out = built_in_cycle(*self._tables, *errors, *measured)
        else:
            out = self._cycle(*errors, *measured)
        roll_r, pitch_r, thrust, tilt_saturated, thrust_saturated, sigma_x, sigma_y, sigma_z, fx, fy = out
        yaw_r = ref.yaw
        self._remember(state.time_s, roll_r, pitch_r, yaw_r, thrust)
        diagnostics = {
            "sigma_x": sigma_x,
            "sigma_y": sigma_y,
            "sigma_z": sigma_z,
            "wind_fx_n": fx,
            "wind_fy_n": fy,
            "tilt_saturated": float(tilt_saturated),
            "thrust_saturated": float(thrust_saturated),
        }
        return AttitudeThrustCommand(roll_r, pitch_r, yaw_r, thrust, diagnostics)

    def _cycle(
        self,
        e_px,
        e_py,
        e_pz,
        e_vx,
        e_vy,
        e_vz,
        a_rx,
        a_ry,
        a_rz,
        vx,
        vy,
        roll_m,
        pitch_m,
        yaw_m,
        yaw_r,
        dt_int,
        dt_shape,
    ) -> tuple:
        """One cycle through the laws' methods (any :class:`~.laws.Law`): the observer on
        the measured velocity, the altitude law and the thrust, the horizontal laws and
        the thrust axis, then the integrators; (roll_r, pitch_r, thrust, tilt saturated,
        thrust saturated, sigma x, y, z, F_hat x, y). :func:`built_in_cycle` is the same
        for the built-in laws."""
        comp_x = comp_y = 0.0
        if self.observer is not None:
            a_thr = thrust_acceleration_xy(self.last_thrust_n, self.mass_kg, roll_m, pitch_m, yaw_m)
            self.observer.update((vx, vy), a_thr, dt_int)
            if self.use_observer:
                comp_x, comp_y = self.observer.compensation_accel_m_s2
        a_z = self.z_law.command(e_pz, e_vz, a_rz, 0.0)
        thrust, thrust_saturated = shape_thrust(self._params, self._state, a_z, roll_m, pitch_m, dt_shape)
        a_x = self.x_law.command(e_px, e_vx, a_rx, comp_x)
        a_y = self.y_law.command(e_py, e_vy, a_ry, comp_y)
        roll_r, pitch_r, tilt_saturated = shape_axis(self._params, self._state, a_x, a_y, thrust, yaw_r, dt_shape)
        self.x_law.advance(dt_int, tilt_saturated)
        self.y_law.advance(dt_int, tilt_saturated)
        self.z_law.advance(dt_int, thrust_saturated)
        sigmas = self.x_law.sigma, self.y_law.sigma, self.z_law.sigma
        return roll_r, pitch_r, thrust, tilt_saturated, thrust_saturated, *sigmas, *self.wind_force_estimate_n


def _reference_finite(ref: Reference) -> bool:
    return all_finite((*ref.position_ned, *ref.velocity_ned, *ref.acceleration_ned, ref.yaw))


@dataclass(frozen=True)
class ControllerRecipe:
    """What a named controller is made of: its three per-axis laws (x, y, z) built from
    the config, and whether the wind observer's estimate is fed to the x, y laws."""

    laws: Callable[[Any], tuple[Law, Law, Law]]
    use_observer: bool


CONTROLLERS: Registry[ControllerRecipe] = Registry("controller")
"""The named controllers (the table in the module docstring), in the order listed."""


def _sliding_laws(config) -> tuple[SlidingModeAxis, SlidingModeAxis, SlidingModeAxis]:
    h, z = config.controller.horizontal, config.controller.altitude
    x = SlidingModeAxis(h.kp, h.k1, 2.0 / 3.0, h.k2, 1.0 / 3.0, h.sat_eps_m_s)
    y = SlidingModeAxis(h.kp, h.k1, 2.0 / 3.0, h.k2, 1.0 / 3.0, h.sat_eps_m_s)
    zl = SlidingModeAxis(z.lambda_z, z.k1, 0.5, z.k2, 0.0, z.sat_eps_m_s)
    return x, y, zl


def _adaptive_law(g) -> SlidingModeAxis:
    gains = AdaptiveGains(g.omega, g.eta, g.epsilon, g.mu, g.alpha_min, g.alpha_max, g.alpha_initial)
    return SlidingModeAxis(g.lambda_, 0.0, 0.5, 0.0, 0.0, g.sat_eps_m_s, adaptive=gains)


def _adaptive_laws(config) -> tuple[SlidingModeAxis, SlidingModeAxis, SlidingModeAxis]:
    a = config.controller.adaptive_sta
    return _adaptive_law(a.x), _adaptive_law(a.y), _adaptive_law(a.z)


def _pid_laws(config) -> tuple[PidAxis, PidAxis, PidAxis]:
    p = config.controller.pid
    x = PidAxis(p.pos_xy_p, p.vel_xy_p, p.vel_xy_i, p.vel_xy_d, p.vel_xy_imax_m_s2, p.vel_xy_filter_hz)
    y = PidAxis(p.pos_xy_p, p.vel_xy_p, p.vel_xy_i, p.vel_xy_d, p.vel_xy_imax_m_s2, p.vel_xy_filter_hz)
    z = PidAxis(p.pos_z_p, p.vel_z_p, p.vel_z_i, 0.0, p.vel_z_imax_m_s2, p.vel_xy_filter_hz)
    return x, y, z


CONTROLLERS.register("sta-observer", ControllerRecipe(_sliding_laws, use_observer=True))
CONTROLLERS.register("sta", ControllerRecipe(_sliding_laws, use_observer=False))
CONTROLLERS.register("adaptive-sta", ControllerRecipe(_adaptive_laws, use_observer=False))
CONTROLLERS.register("pid", ControllerRecipe(_pid_laws, use_observer=False))
CONTROLLERS.register("pid-observer", ControllerRecipe(_pid_laws, use_observer=True))


def make_controller(name: str, config) -> OuterLoopController:
    """Build a named controller from a loaded config (ValueError naming the known ones)."""
    recipe = CONTROLLERS.get(name)
    observer = WindObserver.from_config(config) if recipe.use_observer else None
    return OuterLoopController(name, config, *recipe.laws(config), observer=observer, use_observer=recipe.use_observer)
