"""The SIM_WIND_* parameters: a live wind for the plant, changeable in flight (issue 5).

ArduPilot's SITL exposes its wind as parameters (SIM_WIND_SPD, SIM_WIND_DIR = where the
wind comes FROM, SIM_WIND_TURB; reference section 9) so MAVProxy's ``param set`` changes
it in flight. :class:`ParameterWind` is a plant wind model (``sitl.plant.wind``
protocol) made of the plant's own pieces: an :class:`~sitl.plant.wind.AirVelocityWind`
(mean wind + Dryden turbulence through the drag model) plus the paper's wind as a force
(:class:`~sitl.plant.wind.AdjustableForce`, parameters SIM_WIND_FORCE in N and
SIM_WIND_FDIR, the direction the force pushes toward). The two forces add.

Not modelled: SIM_WIND_T's height profile (the wind acts at full strength at any
height, as with SIM_WIND_T = 1 in the reference flights).
"""

from __future__ import annotations

import math

from sitl.plant.wind import AdjustableForce, AirVelocityWind, DragModel, ForceWind, make_dryden

Vec3 = tuple[float, float, float]


class ParameterWind:
    """Air-velocity wind + force wind, both settable live (see the module docstring)."""

    def __init__(self, config, speed_m_s: float = 0.0, from_deg: float = 180.0, turbulence_m_s: float = 0.0,
                 force_n: float = 0.0, force_dir_deg: float = 90.0, seed: int = 1):
        drag = DragModel.from_config(config.sim.drag)
        self._config = config
        self._seed = seed
        self.air = AirVelocityWind((0.0, 0.0, 0.0), drag, None)
        self.push = AdjustableForce()
        self.forced = ForceWind(self.push, drag)
        self.speed_m_s, self.from_deg, self.force_n_value, self.force_dir_deg = 0.0, from_deg, 0.0, force_dir_deg
        self._time_s = 0.0
        self.set_air(speed_m_s, from_deg)
        self.set_turbulence(turbulence_m_s)
        self.set_force(force_n, force_dir_deg)
        self.force_n: Vec3 = (0.0, 0.0, 0.0)
        self.wind_velocity_ned: Vec3 = (0.0, 0.0, 0.0)
        self.air_velocity_ned: Vec3 = (0.0, 0.0, 0.0)

    @property
    def parameters(self) -> tuple[float, float, float, float, float]:
        """(SIM_WIND_SPD, SIM_WIND_DIR, SIM_WIND_TURB, SIM_WIND_FORCE, SIM_WIND_FDIR)."""
        turb = self.air.turbulence.w20_m_s if self.air.turbulence is not None else 0.0
        return (self.speed_m_s, self.from_deg, turb, self.force_n_value, self.force_dir_deg)

    def set_air(self, speed_m_s: float, from_deg: float) -> None:
        self.speed_m_s, self.from_deg = float(speed_m_s), float(from_deg)
        self.air.set_mean_wind(self.speed_m_s, self.from_deg)

    def set_turbulence(self, w20_m_s: float) -> None:
        if self.air.turbulence is None:
            if w20_m_s <= 0.0:
                return
            self.air.turbulence = make_dryden(self._config, w20_m_s, self._seed)
        self.air.turbulence.w20_m_s = float(w20_m_s)

    def set_force(self, force_n: float, toward_deg: float) -> None:
        self.force_n_value, self.force_dir_deg = float(force_n), float(toward_deg)
        a = math.radians(toward_deg)
        self.push.set((force_n * math.cos(a), force_n * math.sin(a), 0.0), self._time_s)

    def attach(self, params) -> None:
        """Wire the SIM_WIND_* entries of an :class:`AutopilotParameters` to this wind."""
        params.on_change("SIM_WIND_SPD", lambda v: self.set_air(v, self.from_deg))
        params.on_change("SIM_WIND_DIR", lambda v: self.set_air(self.speed_m_s, v))
        params.on_change("SIM_WIND_TURB", self.set_turbulence)
        params.on_change("SIM_WIND_FORCE", lambda v: self.set_force(v, self.force_dir_deg))
        params.on_change("SIM_WIND_FDIR", lambda v: self.set_force(self.force_n_value, v))

    def update(self, t: float, dt: float, position_ned: Vec3, velocity_ned: Vec3) -> Vec3:
        self._time_s = t
        fa = self.air.update(t, dt, position_ned, velocity_ned)
        ff = self.forced.update(t, dt, position_ned, velocity_ned)
        self.force_n = (fa[0] + ff[0], fa[1] + ff[1], fa[2] + ff[2])
        wa, wf = self.air.wind_velocity_ned, self.forced.wind_velocity_ned
        self.wind_velocity_ned = (wa[0] + wf[0], wa[1] + wf[1], wa[2] + wf[2])
        vx, vy, vz = velocity_ned
        self.air_velocity_ned = (vx - self.wind_velocity_ned[0], vy - self.wind_velocity_ned[1], vz - self.wind_velocity_ned[2])
        return self.force_n
