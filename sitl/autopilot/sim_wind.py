"""The SIM_WIND_* parameters: a live wind for the plant with SITL's semantics.

ArduPilot's SITL exposes its wind as parameters (``libraries/SITL/SITL.cpp``) that act
at once when set over MAVLink. :class:`ParameterWind` is a plant wind model
(``sitl.plant.wind`` protocol) that computes the wind vector the way SITL does and turns
the air-relative velocity into a force with the plant's :class:`~sitl.plant.wind.DragModel`;
the paper's wind as a force (:class:`~sitl.plant.force_profiles.AdjustableForce`, parameters
SIM_WIND_FORCE in N and SIM_WIND_FDIR, the direction the force pushes toward) adds to it.

What SITL does with the parameters (``SITL_State::_update_wind`` style, per step):

- no wind at all for the first 5 s after boot (SITL's start delay);
- SIM_WIND_SPD, SIM_WIND_DIR (where the wind comes FROM, deg) and SIM_WIND_DIR_Z
  (deg up from horizontal) are low-pass filtered with SIM_WIND_TC used as a cut-off
  period: the time constant is TC / (2 pi) (measured on the real SITL: a change settles
  in about 0.8 s at the default TC 5);
- the height profile SIM_WIND_T: 0 scales the speed by sqrt(h / SIM_WIND_T_ALT) below
  SIM_WIND_T_ALT, 1 leaves it alone, 2 adds (h - SIM_WIND_T_ALT) * SIM_WIND_T_COEF; the
  speed never goes negative;
- SIM_WIND_TURB: SIM_Aircraft.cpp ``update_wind``'s turbulence, airborne only: a
  horizontal and a vertical speed, first-order IIR filtered Gaussian noise (0.98 per
  step of SITL's 1200 Hz physics, input scaled by 10 TURB), the horizontal one along a
  random azimuth every step.
"""

from __future__ import annotations

import math

import numpy as np

from sitl.plant.force_profiles import AdjustableForce
from sitl.plant.wind import DragModel, ForceWind
from stwind_companion import frames

Vec3 = tuple[float, float, float]

WIND_START_DELAY_S = 5.0
"""SITL_State: the wind is held at zero this long after boot."""
SITL_PHYSICS_HZ = 1200.0
"""The rate SIM_Aircraft's turbulence filter runs at (its 0.98 is per step of it)."""
TURB_IIR = 0.98
TURB_SCALE = 10.0
ON_GROUND_M = 0.01
"""Below this height the vehicle counts as on the ground (no turbulence)."""
PROFILE_SQRT, PROFILE_NONE, PROFILE_LINEAR = 0, 1, 2


class ParameterWind:
    """SITL's parameter wind + the force wind, both settable live (see the module docstring).

    ``profile`` and the other SITL shape settings take SITL's defaults until
    :meth:`attach` wires them to the SIM_WIND_* parameters.
    """

    def __init__(
        self,
        config,
        speed_m_s: float = 0.0,
        from_deg: float = 180.0,
        turbulence_m_s: float = 0.0,
        force_n: float = 0.0,
        force_dir_deg: float = 90.0,
        seed: int = 1,
        profile: int = PROFILE_SQRT,
    ):
        self.drag = DragModel.from_config(config.sim.drag)
        self._rng = np.random.default_rng(seed)
        self.push = AdjustableForce()
        self.forced = ForceWind(self.push, self.drag)
        self.speed_m_s, self.from_deg, self.turbulence_m_s = float(speed_m_s), float(from_deg), float(turbulence_m_s)
        self.dir_z_deg = 0.0
        self.profile = int(profile)
        self.profile_alt_m = 60.0
        self.profile_coef = 0.01
        self.time_constant_param_s = 5.0
        self.force_n_value, self.force_dir_deg = 0.0, force_dir_deg
        self._time_s = 0.0
        self._active = [0.0, self.from_deg, 0.0]  # filtered speed, direction, dir_z
        self._turb_h = 0.0
        self._turb_v = 0.0
        self.set_force(force_n, force_dir_deg)
        self.force_n: Vec3 = (0.0, 0.0, 0.0)
        self.wind_velocity_ned: Vec3 = (0.0, 0.0, 0.0)
        self.air_velocity_ned: Vec3 = (0.0, 0.0, 0.0)

    @property
    def parameters(self) -> tuple[float, float, float, float, float]:
        """(SIM_WIND_SPD, SIM_WIND_DIR, SIM_WIND_TURB, SIM_WIND_FORCE, SIM_WIND_FDIR)."""
        return (self.speed_m_s, self.from_deg, self.turbulence_m_s, self.force_n_value, self.force_dir_deg)

    def set_force(self, force_n: float, toward_deg: float) -> None:
        self.force_n_value, self.force_dir_deg = float(force_n), float(toward_deg)
        a = math.radians(toward_deg)
        self.push.set((force_n * math.cos(a), force_n * math.sin(a), 0.0), self._time_s)

    def attach(self, params) -> None:
        """Wire the SIM_WIND_* entries of an :class:`AutopilotParameters` to this wind
        (the shape settings start from the parameters' values)."""
        setters = {
            "SIM_WIND_SPD": lambda v: setattr(self, "speed_m_s", float(v)),
            "SIM_WIND_DIR": lambda v: setattr(self, "from_deg", float(v)),
            "SIM_WIND_TURB": lambda v: setattr(self, "turbulence_m_s", float(v)),
            "SIM_WIND_DIR_Z": lambda v: setattr(self, "dir_z_deg", float(v)),
            "SIM_WIND_T": lambda v: setattr(self, "profile", int(v)),
            "SIM_WIND_T_ALT": lambda v: setattr(self, "profile_alt_m", float(v)),
            "SIM_WIND_T_COEF": lambda v: setattr(self, "profile_coef", float(v)),
            "SIM_WIND_TC": lambda v: setattr(self, "time_constant_param_s", float(v)),
            "SIM_WIND_FORCE": lambda v: self.set_force(v, self.force_dir_deg),
            "SIM_WIND_FDIR": lambda v: self.set_force(self.force_n_value, v),
        }
        for name, setter in setters.items():
            if name in params:
                params.on_change(name, setter)
                if name.startswith(("SIM_WIND_DIR_Z", "SIM_WIND_T")):
                    setter(params.get(name))

    def _filter(self, dt: float) -> None:
        """SIM_WIND_TC as a cut-off period: time constant TC / (2 pi)."""
        tau = self.time_constant_param_s / (2.0 * math.pi)
        k = 1.0 if tau <= 0.0 else 1.0 - math.exp(-dt / tau)
        for i, goal in enumerate((self.speed_m_s, self.from_deg, self.dir_z_deg)):
            self._active[i] += k * (goal - self._active[i])

    def _profiled_speed(self, height_m: float) -> float:
        speed = self._active[0]
        if self.profile == PROFILE_SQRT and height_m < self.profile_alt_m:
            speed *= math.sqrt(max(height_m / self.profile_alt_m, 0.0)) if self.profile_alt_m > 0.0 else 1.0
        elif self.profile == PROFILE_LINEAR:
            speed += (height_m - self.profile_alt_m) * self.profile_coef
        return max(speed, 0.0)

    def _turbulence(self, dt: float, height_m: float) -> Vec3:
        """SIM_Aircraft ``update_wind``: per-step IIR noise, random azimuth, airborne only."""
        if self.turbulence_m_s <= 0.0 or height_m <= ON_GROUND_M:
            return (0.0, 0.0, 0.0)
        steps = dt * SITL_PHYSICS_HZ
        c = TURB_IIR**steps
        # The same stationary spread as SITL's filter at its own rate.
        sigma = TURB_SCALE * self.turbulence_m_s * math.sqrt((1.0 - TURB_IIR) / (1.0 + TURB_IIR))
        gain = sigma * math.sqrt(1.0 - c * c)
        self._turb_h = c * self._turb_h + gain * self._rng.standard_normal()
        self._turb_v = c * self._turb_v + gain * self._rng.standard_normal()
        azimuth = self._rng.uniform(0.0, 2.0 * math.pi)
        return (math.cos(azimuth) * self._turb_h, math.sin(azimuth) * self._turb_h, self._turb_v)

    def update(self, t: float, dt: float, position_ned: Vec3, velocity_ned: Vec3) -> Vec3:
        self._time_s = t
        height = -position_ned[2]
        wind = (0.0, 0.0, 0.0)
        if t >= WIND_START_DELAY_S:
            self._filter(dt)
            speed = self._profiled_speed(height)
            north, east = frames.wind_from_direction_to_force_direction(self._active[1])
            dz = math.radians(self._active[2])
            h = speed * math.cos(dz)
            tx, ty, tz = self._turbulence(dt, height)
            wind = (h * north + tx, h * east + ty, -speed * math.sin(dz) + tz)
        vx, vy, vz = velocity_ned
        air = (vx - wind[0], vy - wind[1], vz - wind[2])
        fa = self.drag.force_n(air)
        ff = self.forced.update(t, dt, position_ned, velocity_ned)
        self.force_n = (fa[0] + ff[0], fa[1] + ff[1], fa[2] + ff[2])
        wf = self.forced.wind_velocity_ned
        self.wind_velocity_ned = (wind[0] + wf[0], wind[1] + wf[1], wind[2] + wf[2])
        self.air_velocity_ned = (
            vx - self.wind_velocity_ned[0],
            vy - self.wind_velocity_ned[1],
            vz - self.wind_velocity_ned[2],
        )
        return self.force_n
