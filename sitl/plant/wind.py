"""Wind for the simulated quadrotor, as a force or as an air velocity (docs/method.md#plant).

As a force (what the paper does): a force profile of time
(:mod:`sitl.plant.force_profiles`) wrapped by :class:`ForceWind`.

Air velocity (realistic): a mean wind vector plus :class:`DrydenTurbulence`
(MIL-F-8785C, low altitude), turned into a force on the air-relative velocity by
:class:`DragModel`, F = -(c1 + c2 |v_air|) v_air with v_air = v_vehicle - v_wind.

The plant sees one interface, :class:`WindModel`: ``update(t, dt, position_ned,
velocity_ned)`` once per physics step returns the force (N, NED) acting over that step;
afterwards ``force_n`` (the true external force, for scoring the observer),
``wind_velocity_ned`` (where the air moves, m/s, NED; for a WIND message) and
``air_velocity_ned`` (the vehicle's velocity relative to the air) can be read.
:class:`ForceWind` wraps a force profile, :class:`AirVelocityWind` the mean wind and
turbulence; its mean wind and turbulence can be changed in flight (SIM_WIND_*).
Randomness comes only from a seeded ``numpy.random.Generator``.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from sitl.config import DragConfig
from sitl.plant.force_profiles import ZERO, ForceProfile, Vec3, vec3
from stwind_companion import frames

FEET_PER_METRE = 1.0 / 0.3048


# --- drag and turbulence ----------------------------------------------------------------


class DragModel:
    """F = -(c1 + c2 |v_air|) v_air (N, NED): linear rotor drag plus quadratic body drag."""

    __slots__ = ("linear", "quadratic")

    def __init__(self, linear_n_per_m_s: float, quadratic_n_per_m2_s2: float):
        if linear_n_per_m_s < 0.0 or quadratic_n_per_m2_s2 < 0.0:
            raise ValueError("drag coefficients must be >= 0")
        self.linear = float(linear_n_per_m_s)
        self.quadratic = float(quadratic_n_per_m2_s2)

    @classmethod
    def from_config(cls, drag: DragConfig) -> DragModel:
        return cls(drag.linear_n_per_m_s, drag.quadratic_n_per_m2_s2)

    def force_n(self, air_velocity_ned: Vec3) -> Vec3:
        ax, ay, az = air_velocity_ned
        k = -(self.linear + self.quadratic * math.sqrt(ax * ax + ay * ay + az * az))
        return (k * ax, k * ay, k * az)

    def wind_speed_for_force(self, force_n: float) -> float:
        """Wind speed (m/s) whose drag on a vehicle at rest is ``force_n`` (N)."""
        f = abs(float(force_n))
        if self.quadratic == 0.0:
            return f / self.linear if self.linear > 0.0 else math.inf
        c1, c2 = self.linear, self.quadratic
        return (-c1 + math.sqrt(c1 * c1 + 4.0 * c2 * f)) / (2.0 * c2)


class DrydenTurbulence:
    """MIL-F-8785C low-altitude Dryden gusts (docs/method.md#plant), in the mean-wind axes.

    With h in ft (floored at ``min_altitude_m``, the model's 10 ft lower bound):
    L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2; sigma_w = 0.1 W20,
    sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, and the shaping filters

        H_u = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u/V) s)
        H_v = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v/V) s) / (1 + (L_v/V) s)^2   (w alike)

    with V the airspeed floored at ``min_airspeed_m_s`` (the frozen-turbulence assumption
    fails at hover; control_anchors 6). With these forms, two-sided white noise of PSD pi
    gives an output of standard deviation exactly sigma, so the discrete filters are
    driven by samples N(0, pi/dt). Discretisation: exact for a noise sample held over the
    step. H_v is split as K (sqrt(3)/(1 + tau s) + (1 - sqrt(3))/(1 + tau s)^2), two
    cascaded lags x1, x2 whose exact zero-order-hold step is
    x1 <- a x1 + (1 - a) n, x2 <- a x2 + (dt/tau) a x1 + (1 - a - (dt/tau) a) n, a = e^(-dt/tau).
    The coefficients follow V, h and W20 (recomputed whenever one changes), so a changing
    airspeed keeps the variance right and ``w20_m_s`` may be set in flight. u is along the mean wind (north when calm), v to
    its right, w down.
    """

    def __init__(self, w20_m_s: float, rng: np.random.Generator, min_airspeed_m_s: float, min_altitude_m: float):
        if w20_m_s < 0.0 or min_airspeed_m_s <= 0.0 or min_altitude_m <= 0.0:
            raise ValueError("Dryden: need W20 >= 0 and positive airspeed and altitude floors")
        self.w20_m_s = float(w20_m_s)
        self.min_airspeed_m_s = float(min_airspeed_m_s)
        self.min_altitude_m = float(min_altitude_m)
        self._rng = rng
        self._noise: list[list[float]] = []
        self._x_u = 0.0
        self._v1 = self._v2 = self._w1 = self._w2 = 0.0
        self._key: tuple[float, ...] | None = None
        self._coeffs: tuple[float, ...] = ()
        self.velocity_uvw = ZERO

    def scales(self, altitude_m: float) -> tuple[float, float, float, float]:
        """(L_u, L_w, sigma_u, sigma_w) in m and m/s at this altitude (floored)."""
        h_ft = max(altitude_m, self.min_altitude_m) * FEET_PER_METRE
        base = 0.177 + 0.000823 * h_ft
        l_u = h_ft / base**1.2 / FEET_PER_METRE
        l_w = h_ft / FEET_PER_METRE
        sigma_w = 0.1 * self.w20_m_s
        return l_u, l_w, sigma_w / base**0.4, sigma_w

    def _normals(self) -> list[float]:
        if not self._noise:
            # Blocks of samples: one Generator call per 4096 steps keeps the hot path cheap.
            self._noise = self._rng.standard_normal((4096, 3)).tolist()
            self._noise.reverse()
        return self._noise.pop()

    def _coefficients(self, dt: float, altitude_m: float, airspeed_m_s: float) -> tuple[float, ...]:
        """(a_u, r_u, a_w, r_w, k_u, k_v, k_w): lag factors e^(-dt/tau), dt/tau, output gains."""
        key = (dt, max(altitude_m, self.min_altitude_m), max(airspeed_m_s, self.min_airspeed_m_s), self.w20_m_s)
        if key != self._key:  # recomputed only when h, V or W20 changed (h and V floored at hover)
            self._key = key
            v_air = key[2]
            l_u, l_w, sigma_u, sigma_w = self.scales(altitude_m)
            r_u, r_w = dt * v_air / l_u, dt * v_air / l_w
            self._coeffs = (
                math.exp(-r_u),
                r_u,
                math.exp(-r_w),
                r_w,
                sigma_u * math.sqrt(2.0 * l_u / (math.pi * v_air)),
                sigma_u * math.sqrt(l_u / (math.pi * v_air)),
                sigma_w * math.sqrt(l_w / (math.pi * v_air)),
            )
        return self._coeffs

    def update(self, dt: float, altitude_m: float, airspeed_m_s: float) -> Vec3:
        """One step; returns the gust velocity (u, v, w) in m/s."""
        if self.w20_m_s == 0.0:
            self.velocity_uvw = ZERO
            return ZERO
        a_u, r_u, a_w, r_w, k_u, k_v, k_w = self._coefficients(dt, altitude_m, airspeed_m_s)
        drive = math.sqrt(math.pi / dt)  # N(0, pi/dt) from N(0, 1)
        nu, nv, nw = self._normals()
        # u: first-order lag; v and w: the second-order form (L_v = L_u).
        self._x_u = a_u * self._x_u + (1.0 - a_u) * drive * nu
        v, self._v1, self._v2 = self._second_order(self._v1, self._v2, a_u, r_u, drive * nv)
        w, self._w1, self._w2 = self._second_order(self._w1, self._w2, a_w, r_w, drive * nw)
        self.velocity_uvw = (k_u * self._x_u, k_v * v, k_w * w)
        return self.velocity_uvw

    @staticmethod
    def _second_order(x1: float, x2: float, a: float, r: float, n: float) -> tuple[float, float, float]:
        """(unit-gain output, x1, x2) of (1 + sqrt(3) tau s)/(1 + tau s)^2 after one ZOH step
        (r = dt/tau, a = e^-r)."""
        x2 = a * x2 + r * a * x1 + (1.0 - a - r * a) * n
        x1 = a * x1 + (1.0 - a) * n
        return _SQRT3 * x1 + (1.0 - _SQRT3) * x2, x1, x2


_SQRT3 = math.sqrt(3.0)


# --- the plant's interface --------------------------------------------------------------


class WindModel(Protocol):
    """What the plant calls once per physics step (see the module docstring)."""

    force_n: Vec3
    wind_velocity_ned: Vec3
    air_velocity_ned: Vec3

    def update(self, t: float, dt: float, position_ned: Vec3, velocity_ned: Vec3) -> Vec3: ...


class ForceWind:
    """Wind given directly as a force (the paper's model): F_wind = profile(t), no drag.

    ``drag`` (optional) only names the equivalent wind: the speed whose drag on a
    vehicle at rest would be this force, reported as ``wind_velocity_ned`` along the
    force's horizontal direction.
    """

    def __init__(self, profile: ForceProfile, drag: DragModel | None = None):
        self.profile = profile
        self.drag = drag
        self.force_n: Vec3 = ZERO
        self.wind_velocity_ned: Vec3 = ZERO
        self.air_velocity_ned: Vec3 = ZERO

    def update(self, t: float, dt: float, position_ned: Vec3, velocity_ned: Vec3) -> Vec3:
        f = self.profile.force_n(t)
        self.force_n = f
        self.air_velocity_ned = velocity_ned
        if self.drag is not None:
            horizontal = math.hypot(f[0], f[1])
            if horizontal > 0.0:
                k = self.drag.wind_speed_for_force(horizontal) / horizontal
                self.wind_velocity_ned = (k * f[0], k * f[1], 0.0)
                vx, vy, vz = velocity_ned
                self.air_velocity_ned = (vx - k * f[0], vy - k * f[1], vz)
            else:
                self.wind_velocity_ned = ZERO
        return f


class AirVelocityWind:
    """Mean wind + optional Dryden turbulence through a drag model (docs/method.md#plant).

    The mean wind can be changed in flight (:meth:`set_mean_wind`, like SIM_WIND_SPD/DIR);
    changes are approached with a first-order filter of ``mean_time_constant_s`` (0 =
    at once), as ArduPilot's SITL smooths SIM_WIND_* changes. The turbulence intensity
    W20 is :attr:`turbulence` ``.w20_m_s`` (0 = none), also settable live.
    """

    def __init__(
        self,
        mean_wind_ned,
        drag: DragModel,
        turbulence: DrydenTurbulence | None = None,
        mean_time_constant_s: float = 0.0,
    ):
        self.drag = drag
        self.turbulence = turbulence
        self.mean_wind_ned: Vec3 = vec3(mean_wind_ned, "mean wind")
        self._mean_target: Vec3 = self.mean_wind_ned
        self.mean_time_constant_s = max(0.0, float(mean_time_constant_s))
        self.force_n: Vec3 = ZERO
        self.wind_velocity_ned: Vec3 = self.mean_wind_ned
        self.air_velocity_ned: Vec3 = ZERO

    def set_mean_wind(self, speed_m_s: float, from_direction_deg: float, vertical_deg: float = 0.0) -> None:
        """Wind of ``speed_m_s`` blowing FROM ``from_direction_deg`` (true, like SIM_WIND_DIR);
        ``vertical_deg`` > 0 tilts it upward (SIM_WIND_DIR_Z)."""
        if not (math.isfinite(speed_m_s) and math.isfinite(from_direction_deg) and math.isfinite(vertical_deg)):
            raise ValueError("wind speed and directions must be finite")
        north, east = frames.wind_from_direction_to_force_direction(from_direction_deg)
        dz = math.radians(vertical_deg)
        h = speed_m_s * math.cos(dz)
        self._mean_target = (h * north, h * east, -speed_m_s * math.sin(dz))
        if self.mean_time_constant_s == 0.0:
            self.mean_wind_ned = self._mean_target

    def update(self, t: float, dt: float, position_ned: Vec3, velocity_ned: Vec3) -> Vec3:
        if self.mean_wind_ned != self._mean_target:
            k = 1.0 - math.exp(-dt / self.mean_time_constant_s)
            m, g = self.mean_wind_ned, self._mean_target
            self.mean_wind_ned = (m[0] + k * (g[0] - m[0]), m[1] + k * (g[1] - m[1]), m[2] + k * (g[2] - m[2]))
        mx, my, mz = self.mean_wind_ned
        vx, vy, vz = velocity_ned
        wx, wy, wz = mx, my, mz
        if self.turbulence is not None:
            speed_h = math.hypot(mx, my)
            airspeed = math.sqrt((vx - mx) ** 2 + (vy - my) ** 2 + (vz - mz) ** 2)
            u, v, w = self.turbulence.update(dt, -position_ned[2], airspeed)
            cn, ce = (mx / speed_h, my / speed_h) if speed_h > 0.0 else (1.0, 0.0)
            wx, wy, wz = mx + u * cn - v * ce, my + u * ce + v * cn, mz + w
        self.wind_velocity_ned = (wx, wy, wz)
        self.air_velocity_ned = (vx - wx, vy - wy, vz - wz)
        self.force_n = self.drag.force_n(self.air_velocity_ned)
        return self.force_n


def make_dryden(config, w20_m_s: float, seed: int) -> DrydenTurbulence:
    """Dryden turbulence with the floors of ``sim.turbulence`` and its own seeded generator."""
    t = config.sim.turbulence
    return DrydenTurbulence(w20_m_s, np.random.default_rng(seed), t.min_airspeed_m_s, t.min_altitude_m)
