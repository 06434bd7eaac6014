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

from stwind_companion.control.laws import AdaptiveGains, Law, PidAxis, SlidingModeAxis
from stwind_companion.control.observer import WindObserver, thrust_acceleration_xy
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


def thrust_axis_xy(
    a_x: float, a_y: float, thrust_n: float, mass_kg: float, sin_angle_max: float
) -> tuple[float, float, bool]:
    """u = -m a_h / T, the horizontal part of the commanded thrust axis R e3 (paper eqs.
    35, 50 in NED), its norm bounded by sin(angle_max) by scaling the vector, not by
    clipping an axis (docs/method.md#tilt-limit). Returns (u_x, u_y, saturated)."""
    k = -mass_kg / thrust_n
    u_x, u_y = k * a_x, k * a_y
    norm = math.hypot(u_x, u_y)
    saturated = norm > sin_angle_max
    if saturated:
        s = sin_angle_max / norm
        u_x, u_y = u_x * s, u_y * s
    return u_x, u_y, saturated


def attitude_from_thrust_axis(u_x: float, u_y: float, yaw: float) -> tuple[float, float]:
    """(roll_r, pitch_r) whose thrust axis has horizontal part (u_x, u_y) at ``yaw``:
    phi_r = asin(S psi u_x - C psi u_y), theta_r = asin((C psi u_x + S psi u_y) / C phi_r)."""
    c, s = math.cos(yaw), math.sin(yaw)
    roll = math.asin(_unit_clamp(s * u_x - c * u_y))
    pitch = math.asin(_unit_clamp((c * u_x + s * u_y) / math.cos(roll)))
    return roll, pitch


def _unit_clamp(x: float) -> float:
    """x clamped to [-1, 1] (asin's and acos's domain against rounding)."""
    return -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)


def tilt_limited_attitude(
    a_x: float, a_y: float, thrust_n: float, mass_kg: float, yaw: float, sin_angle_max: float
) -> tuple[float, float, bool]:
    """Horizontal acceleration -> (roll_r, pitch_r, saturated) under the tilt limit."""
    u_x, u_y, saturated = thrust_axis_xy(a_x, a_y, thrust_n, mass_kg, sin_angle_max)
    return (*attitude_from_thrust_axis(u_x, u_y, yaw), saturated)


def limit_axis_step(
    u_prev: tuple[float, float], u: tuple[float, float], max_angle_rad: float
) -> tuple[float, float, bool]:
    """Turn the thrust axis from ``u_prev`` towards ``u`` (horizontal parts of unit
    vectors, upper hemisphere) by at most ``max_angle_rad``: (u_x, u_y, limited)."""
    x0, y0 = u_prev
    x1, y1 = u
    z0 = math.sqrt(max(0.0, 1.0 - x0**2 - y0**2))
    z1 = math.sqrt(max(0.0, 1.0 - x1**2 - y1**2))
    angle = math.acos(_unit_clamp(x0 * x1 + y0 * y1 + z0 * z1))
    if angle <= max_angle_rad:
        return x1, y1, False
    # slerp from u_prev's axis towards u's by max_angle
    s = math.sin(angle)
    w0, w1 = math.sin(angle - max_angle_rad) / s, math.sin(max_angle_rad) / s
    return w0 * x0 + w1 * x1, w0 * y0 + w1 * y1, True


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
        self.reset()

    def reset(self) -> None:
        """Forget all integral and observer state; the next update starts afresh (and
        unshaped: prefer :meth:`engage` where the vehicle's state is known)."""
        for law in (self.x_law, self.y_law, self.z_law):
            law.reset()
        if self.observer is not None:
            self.observer.reset()
        self._last_thrust_n = self.mass_kg * GRAVITY_M_S2
        self._last_axis: tuple[float, float] | None = None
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
        self._last_thrust_n = thrust
        u_x, u_y, _ = thrust_axis_xy(a_thr[0], a_thr[1], thrust, self.mass_kg, 1.0)
        self._last_axis = (u_x, u_y)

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
        return self._last_thrust_n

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
            ax_m, ay_m = thrust_acceleration_xy(self._last_thrust_n, self.mass_kg, roll_m, pitch_m, yaw_m)
            bx, by = self.observer.disturbance_accel_m_s2 if self.observer is not None else (0.0, 0.0)
            az_m = GRAVITY_M_S2 - self._last_thrust_n * math.cos(roll_m) * math.cos(pitch_m) / self.mass_kg
            (px, py, pz), (vx_p, vy_p, vz_p) = self.predict(
                state.time_s, state.position_ned, state.velocity_ned, (ax_m + bx, ay_m + by, az_m)
            )
        else:
            vx_p, vy_p, vz_p = vx, vy, vz
        rx, ry, rz = ref.position_ned
        rvx, rvy, rvz = ref.velocity_ned
        rax, ray, raz = ref.acceleration_ned

        comp_x = comp_y = 0.0
        observer = self.observer
        if observer is not None:
            a_thr = thrust_acceleration_xy(self._last_thrust_n, self.mass_kg, roll_m, pitch_m, yaw_m)
            observer.update((vx, vy), a_thr, dt_int)
            if self.use_observer:
                comp_x, comp_y = observer.compensation_accel_m_s2

        # Vertical: a_z command -> T = m (g - a_z) / (c phi c theta), measured angles
        # (paper eqs. 19-29), clamped to the limits and to the thrust rate.
        a_z = self.z_law.command(pz - rz, vz_p - rvz, raz, 0.0)
        cc = max(MIN_THRUST_COSINE, math.cos(roll_m) * math.cos(pitch_m))
        thrust_raw = self.mass_kg * (GRAVITY_M_S2 - a_z) / cc
        thrust = min(self.thrust_max_n, max(self.thrust_min_n, thrust_raw))
        if self._last_axis is not None:
            step = self.thrust_rate_max_n_s * dt_shape
            thrust = min(self._last_thrust_n + step, max(self._last_thrust_n - step, thrust))
        thrust_saturated = thrust != thrust_raw

        # Horizontal (paper eqs. 38-50), then the tilt-limited, rate-limited thrust axis.
        a_x = self.x_law.command(px - rx, vx_p - rvx, rax, comp_x)
        a_y = self.y_law.command(py - ry, vy_p - rvy, ray, comp_y)
        yaw_r = ref.yaw
        u_x, u_y, tilt_saturated = thrust_axis_xy(a_x, a_y, thrust, self.mass_kg, self._sin_angle_max)
        if self._last_axis is not None:
            u_x, u_y, rate_limited = limit_axis_step(self._last_axis, (u_x, u_y), self.tilt_rate_max_rad_s * dt_shape)
            tilt_saturated = tilt_saturated or rate_limited
        self._last_axis = (u_x, u_y)
        roll_r, pitch_r = attitude_from_thrust_axis(u_x, u_y, yaw_r)

        self.x_law.advance(dt_int, tilt_saturated)
        self.y_law.advance(dt_int, tilt_saturated)
        self.z_law.advance(dt_int, thrust_saturated)
        self._last_thrust_n = thrust
        self._remember(state.time_s, roll_r, pitch_r, yaw_r, thrust)
        fx, fy = self.wind_force_estimate_n
        diagnostics = {
            "sigma_x": self.x_law.sigma,
            "sigma_y": self.y_law.sigma,
            "sigma_z": self.z_law.sigma,
            "wind_fx_n": fx,
            "wind_fy_n": fy,
            "tilt_saturated": float(tilt_saturated),
            "thrust_saturated": float(thrust_saturated),
        }
        return AttitudeThrustCommand(roll_r, pitch_r, yaw_r, thrust, diagnostics)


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
