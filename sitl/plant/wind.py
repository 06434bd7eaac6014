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

The air-velocity wind's step is a kernel (:mod:`sitl.plant.jit`: :func:`air_wind_step`,
:func:`dryden_step`) on state vectors the Python objects own, so the plant runs it inside
its own kernel for all the steps of one ``advance``; the objects' attributes read and
write those vectors.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from sitl.config import DragConfig
from sitl.plant.force_profiles import ZERO, ForceProfile, Vec3, vec3
from sitl.plant.jit import COMPILED, floats, kernel, state_vector
from stwind_companion import frames

FEET_PER_METRE = 1.0 / 0.3048


# --- drag and turbulence ----------------------------------------------------------------


def _drag_force(linear: float, quadratic: float, ax: float, ay: float, az: float) -> Vec3:
    k = -(linear + quadratic * math.sqrt(ax * ax + ay * ay + az * az))
    return (k * ax, k * ay, k * az)


# DragModel.force_n calls the plain function (no dispatch per call from Python, e.g. the
# SIM_WIND_* parameter wind's per-step path); the kernels call its compiled form.
drag_force = kernel(_drag_force)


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
        return _drag_force(self.linear, self.quadratic, ax, ay, az)

    def wind_speed_for_force(self, force_n: float) -> float:
        """Wind speed (m/s) whose drag on a vehicle at rest is ``force_n`` (N)."""
        f = abs(float(force_n))
        if self.quadratic == 0.0:
            return f / self.linear if self.linear > 0.0 else math.inf
        c1, c2 = self.linear, self.quadratic
        return (-c1 + math.sqrt(c1 * c1 + 4.0 * c2 * f)) / (2.0 * c2)


# The Dryden state vector (DrydenTurbulence.state): the filters' states, the last output
# (u, v, w), the key (dt, floored h, floored V, W20) the coefficients were computed for
# and whether there is one, the coefficients (a_u, r_u, a_w, r_w, k_u, k_v, k_w), the
# intensity W20 and the index of the next unused row of normals.
D_XU, D_V1, D_V2, D_W1, D_W2, D_UVW, D_KEY, D_KEYED, D_COEFFS, D_W20, D_NEXT = 0, 1, 2, 3, 4, 5, 8, 12, 13, 20, 21
D_STATE_SIZE = 22
# Its parameters: the airspeed and altitude floors.
D_MIN_AIRSPEED, D_MIN_ALTITUDE = 0, 1
NOISE_BLOCK_ROWS = 4096
"""Rows of 3 normals drawn from Dryden's Generator at a time."""


@kernel
def _floored(x: float, floor: float) -> float:
    """``max(x, floor)`` as Python computes it (x unless floor > x)."""
    return floor if floor > x else x


@kernel
def dryden_scales(altitude_m: float, min_altitude_m: float, w20_m_s: float):
    """(L_u, L_w, sigma_u, sigma_w) in m and m/s at this altitude (floored), see DrydenTurbulence."""
    h_ft = _floored(altitude_m, min_altitude_m) * FEET_PER_METRE
    base = 0.177 + 0.000823 * h_ft
    l_u = h_ft / base**1.2 / FEET_PER_METRE
    l_w = h_ft / FEET_PER_METRE
    sigma_w = 0.1 * w20_m_s
    return l_u, l_w, sigma_w / base**0.4, sigma_w


@kernel
def _second_order(x1: float, x2: float, a: float, r: float, n: float):
    """(unit-gain output, x1, x2) of (1 + sqrt(3) tau s)/(1 + tau s)^2 after one ZOH step
    (r = dt/tau, a = e^-r)."""
    x2 = a * x2 + r * a * x1 + (1.0 - a - r * a) * n
    x1 = a * x1 + (1.0 - a) * n
    return _SQRT3 * x1 + (1.0 - _SQRT3) * x2, x1, x2


@kernel
def dryden_step(d, dp, noise, dt: float, altitude_m: float, airspeed_m_s: float):
    """One step of the turbulence in state vector ``d`` (parameters ``dp``), its normals
    read from ``noise`` (3 per row, row d[D_NEXT] next); returns the gust (u, v, w), m/s."""
    w20 = d[D_W20]
    if w20 == 0.0:
        d[D_UVW], d[D_UVW + 1], d[D_UVW + 2] = 0.0, 0.0, 0.0
        return 0.0, 0.0, 0.0
    h = _floored(altitude_m, dp[D_MIN_ALTITUDE])
    v_air = _floored(airspeed_m_s, dp[D_MIN_AIRSPEED])
    if d[D_KEYED] == 0.0 or d[D_KEY] != dt or d[D_KEY + 1] != h or d[D_KEY + 2] != v_air or d[D_KEY + 3] != w20:
        # recomputed only when h, V or W20 changed (h and V floored at hover)
        d[D_KEY], d[D_KEY + 1], d[D_KEY + 2], d[D_KEY + 3], d[D_KEYED] = dt, h, v_air, w20, 1.0
        l_u, l_w, sigma_u, sigma_w = dryden_scales(altitude_m, dp[D_MIN_ALTITUDE], w20)
        r_u, r_w = dt * v_air / l_u, dt * v_air / l_w
        d[D_COEFFS] = math.exp(-r_u)
        d[D_COEFFS + 1] = r_u
        d[D_COEFFS + 2] = math.exp(-r_w)
        d[D_COEFFS + 3] = r_w
        d[D_COEFFS + 4] = sigma_u * math.sqrt(2.0 * l_u / (math.pi * v_air))
        d[D_COEFFS + 5] = sigma_u * math.sqrt(l_u / (math.pi * v_air))
        d[D_COEFFS + 6] = sigma_w * math.sqrt(l_w / (math.pi * v_air))
    a_u, r_u, a_w, r_w = d[D_COEFFS], d[D_COEFFS + 1], d[D_COEFFS + 2], d[D_COEFFS + 3]
    k_u, k_v, k_w = d[D_COEFFS + 4], d[D_COEFFS + 5], d[D_COEFFS + 6]
    drive = math.sqrt(math.pi / dt)  # N(0, pi/dt) from N(0, 1)
    row = int(d[D_NEXT])
    d[D_NEXT] = row + 1.0
    nu, nv, nw = noise[3 * row], noise[3 * row + 1], noise[3 * row + 2]
    # u: first-order lag; v and w: the second-order form (L_v = L_u).
    d[D_XU] = a_u * d[D_XU] + (1.0 - a_u) * drive * nu
    v, d[D_V1], d[D_V2] = _second_order(d[D_V1], d[D_V2], a_u, r_u, drive * nv)
    w, d[D_W1], d[D_W2] = _second_order(d[D_W1], d[D_W2], a_w, r_w, drive * nw)
    u, v, w = k_u * d[D_XU], k_v * v, k_w * w
    d[D_UVW], d[D_UVW + 1], d[D_UVW + 2] = u, v, w
    return u, v, w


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

    The step is the kernel :func:`dryden_step` on :attr:`state` (see :mod:`sitl.plant.jit`),
    so the plant can run it inside its own kernel. The normals come from ``rng`` in blocks
    of NOISE_BLOCK_ROWS x 3, drawn when a step needs them or, for a kernel call of several
    steps, before it (:meth:`reserve`): the Generator must be this model's alone, then
    drawing early gives the same numbers.
    """

    def __init__(self, w20_m_s: float, rng: np.random.Generator, min_airspeed_m_s: float, min_altitude_m: float):
        if w20_m_s < 0.0 or min_airspeed_m_s <= 0.0 or min_altitude_m <= 0.0:
            raise ValueError("Dryden: need W20 >= 0 and positive airspeed and altitude floors")
        self._rng = rng
        self.state = state_vector([0.0] * D_STATE_SIZE)
        self.state[D_W20] = float(w20_m_s)
        self.params = state_vector((min_airspeed_m_s, min_altitude_m))
        self.noise = state_vector(())  # rows of 3 normals, row state[D_NEXT] the next unused

    @property
    def w20_m_s(self) -> float:
        return float(self.state[D_W20])

    @w20_m_s.setter
    def w20_m_s(self, value: float) -> None:
        self.state[D_W20] = float(value)

    @property
    def min_airspeed_m_s(self) -> float:
        return float(self.params[D_MIN_AIRSPEED])

    @property
    def min_altitude_m(self) -> float:
        return float(self.params[D_MIN_ALTITUDE])

    @property
    def velocity_uvw(self) -> Vec3:
        """The gust (u, v, w) of the last step, m/s."""
        return floats(self.state, D_UVW, D_UVW + 3)

    def scales(self, altitude_m: float) -> tuple[float, float, float, float]:
        """(L_u, L_w, sigma_u, sigma_w) in m and m/s at this altitude (floored)."""
        return dryden_scales(float(altitude_m), self.min_altitude_m, self.w20_m_s)

    def reserve(self, steps: int) -> None:
        """Normals for ``steps`` more steps in :attr:`noise` (none needed while W20 is 0)."""
        if self.state[D_W20] == 0.0:
            return
        row = int(self.state[D_NEXT])
        left = len(self.noise) // 3 - row
        if left >= steps:
            return
        # One Generator call per NOISE_BLOCK_ROWS steps keeps the hot path cheap.
        blocks = [
            self._rng.standard_normal((NOISE_BLOCK_ROWS, 3)).ravel()
            for _ in range(-(-(steps - left) // NOISE_BLOCK_ROWS))
        ]
        if COMPILED:
            self.noise = np.concatenate([self.noise[3 * row :], *blocks])
        else:
            self.noise = self.noise[3 * row :] + [x for b in blocks for x in b.tolist()]
        self.state[D_NEXT] = 0.0

    def update(self, dt: float, altitude_m: float, airspeed_m_s: float) -> Vec3:
        """One step; returns the gust velocity (u, v, w) in m/s."""
        self.reserve(1)
        u, v, w = dryden_step(self.state, self.params, self.noise, float(dt), float(altitude_m), float(airspeed_m_s))
        return (u, v, w)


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


# The air-velocity wind's state vector (AirVelocityWind.state): the mean wind, its
# target, and the last step's wind velocity, air-relative velocity and force (NED).
A_MEAN, A_TARGET, A_WIND, A_AIR, A_FORCE = 0, 3, 6, 9, 12
A_STATE_SIZE = 15
# Its parameters: the mean wind's time constant (s), the drag coefficients, whether
# there is turbulence (1.0) or not.
A_TIME_CONSTANT, A_LINEAR, A_QUADRATIC, A_TURBULENT = 0, 1, 2, 3


@kernel
def air_wind_step(a, ap, d, dp, noise, dt: float, altitude_m: float, vx: float, vy: float, vz: float):
    """One step of the air-velocity wind in state vector ``a`` (parameters ``ap``; the
    turbulence's ``d``, ``dp``, ``noise`` as :func:`dryden_step`) for a vehicle at this
    altitude and velocity (NED); returns the drag force (N, NED), see AirVelocityWind."""
    mx, my, mz = a[A_MEAN], a[A_MEAN + 1], a[A_MEAN + 2]
    gx, gy, gz = a[A_TARGET], a[A_TARGET + 1], a[A_TARGET + 2]
    if mx != gx or my != gy or mz != gz:
        k = 1.0 - math.exp(-dt / ap[A_TIME_CONSTANT])
        mx, my, mz = mx + k * (gx - mx), my + k * (gy - my), mz + k * (gz - mz)
        a[A_MEAN], a[A_MEAN + 1], a[A_MEAN + 2] = mx, my, mz
    wx, wy, wz = mx, my, mz
    if ap[A_TURBULENT] != 0.0:
        speed_h = math.hypot(mx, my)
        airspeed = math.sqrt((vx - mx) ** 2 + (vy - my) ** 2 + (vz - mz) ** 2)
        u, v, w = dryden_step(d, dp, noise, dt, altitude_m, airspeed)
        cn, ce = 1.0, 0.0
        if speed_h > 0.0:
            cn, ce = mx / speed_h, my / speed_h
        wx, wy, wz = mx + u * cn - v * ce, my + u * ce + v * cn, mz + w
    ax, ay, az = vx - wx, vy - wy, vz - wz
    fx, fy, fz = drag_force(ap[A_LINEAR], ap[A_QUADRATIC], ax, ay, az)
    a[A_WIND], a[A_WIND + 1], a[A_WIND + 2] = wx, wy, wz
    a[A_AIR], a[A_AIR + 1], a[A_AIR + 2] = ax, ay, az
    a[A_FORCE], a[A_FORCE + 1], a[A_FORCE + 2] = fx, fy, fz
    return fx, fy, fz


class AirVelocityWind:
    """Mean wind + optional Dryden turbulence through a drag model (docs/method.md#plant).

    The mean wind can be changed in flight (:meth:`set_mean_wind`, like SIM_WIND_SPD/DIR);
    changes are approached with a first-order filter of ``mean_time_constant_s`` (0 =
    at once), as ArduPilot's SITL smooths SIM_WIND_* changes. The turbulence intensity
    W20 is :attr:`turbulence` ``.w20_m_s`` (0 = none), also settable live.

    The step is the kernel :func:`air_wind_step` on :attr:`state` and :attr:`params` (and
    the turbulence's vectors): the plant runs it inside its own kernel for all the steps
    of one call (:meth:`kernel_vectors`), :meth:`update` for one.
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
        mean = vec3(mean_wind_ned, "mean wind")
        self.state = state_vector([*mean, *mean, *mean, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        self.params = state_vector(
            (max(0.0, float(mean_time_constant_s)), drag.linear, drag.quadratic, 0.0 if turbulence is None else 1.0)
        )
        self._calm = None if turbulence is not None else (state_vector(()), state_vector(()), state_vector(()))

    @property
    def mean_time_constant_s(self) -> float:
        return float(self.params[A_TIME_CONSTANT])

    @property
    def mean_wind_ned(self) -> Vec3:
        """The mean wind now (m/s, NED), on its way to the last :meth:`set_mean_wind`."""
        return floats(self.state, A_MEAN, A_MEAN + 3)

    @property
    def force_n(self) -> Vec3:
        return floats(self.state, A_FORCE, A_FORCE + 3)

    @property
    def wind_velocity_ned(self) -> Vec3:
        return floats(self.state, A_WIND, A_WIND + 3)

    @property
    def air_velocity_ned(self) -> Vec3:
        return floats(self.state, A_AIR, A_AIR + 3)

    def set_mean_wind(self, speed_m_s: float, from_direction_deg: float, vertical_deg: float = 0.0) -> None:
        """Wind of ``speed_m_s`` blowing FROM ``from_direction_deg`` (true, like SIM_WIND_DIR);
        ``vertical_deg`` > 0 tilts it upward (SIM_WIND_DIR_Z)."""
        if not (math.isfinite(speed_m_s) and math.isfinite(from_direction_deg) and math.isfinite(vertical_deg)):
            raise ValueError("wind speed and directions must be finite")
        north, east = frames.wind_from_direction_to_force_direction(from_direction_deg)
        dz = math.radians(vertical_deg)
        h = speed_m_s * math.cos(dz)
        s = self.state
        s[A_TARGET], s[A_TARGET + 1], s[A_TARGET + 2] = h * north, h * east, -speed_m_s * math.sin(dz)
        if self.params[A_TIME_CONSTANT] == 0.0:
            s[A_MEAN], s[A_MEAN + 1], s[A_MEAN + 2] = s[A_TARGET], s[A_TARGET + 1], s[A_TARGET + 2]

    def kernel_vectors(self, steps: int) -> tuple:
        """(state, params, turbulence state, turbulence params, normals) for
        :func:`air_wind_step`, with normals for ``steps`` steps."""
        if self._calm is not None:
            return (self.state, self.params, *self._calm)
        d = self.turbulence
        d.reserve(steps)
        return (self.state, self.params, d.state, d.params, d.noise)

    def update(self, t: float, dt: float, position_ned: Vec3, velocity_ned: Vec3) -> Vec3:
        vx, vy, vz = velocity_ned
        return air_wind_step(
            *self.kernel_vectors(1), float(dt), -float(position_ned[2]), float(vx), float(vy), float(vz)
        )


def make_dryden(config, w20_m_s: float, seed: int) -> DrydenTurbulence:
    """Dryden turbulence with the floors of ``sim.turbulence`` and its own seeded generator."""
    t = config.sim.turbulence
    return DrydenTurbulence(w20_m_s, np.random.default_rng(seed), t.min_airspeed_m_s, t.min_altitude_m)
