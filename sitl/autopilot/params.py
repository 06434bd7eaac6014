"""The fake firmware's parameters, under ArduCopter's names and units.

The table is what PARAM_REQUEST_LIST / READ / SET see: names, MAV_PARAM_TYPE, value in
ArduCopter's unit (cm/s, cdeg ...). The firmware reads them back in SI through the
typed accessors of :class:`AutopilotParameters`, so a ``param set`` from a ground
station acts at once (GUID_TIMEOUT, ANGLE_MAX, LAND_SPEED, wind ...).

Values set over MAVLink are constrained to the ranges ArduCopter documents (the
firmware constrains them where it uses them; doing it once here keeps every consumer
safe) and rounded for integer types; a non-finite value is refused. Listeners can be
attached to a name (the wind parameters drive the plant's live wind model).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

logger = logging.getLogger(__name__)

INT_TYPES = {
    mavlink.MAV_PARAM_TYPE_UINT8,
    mavlink.MAV_PARAM_TYPE_INT8,
    mavlink.MAV_PARAM_TYPE_INT16,
    mavlink.MAV_PARAM_TYPE_INT32,
}
HOVER_LEARN_TC_S = 10.0
INT8 = mavlink.MAV_PARAM_TYPE_INT8
INT16 = mavlink.MAV_PARAM_TYPE_INT16
INT32 = mavlink.MAV_PARAM_TYPE_INT32
REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
SITL_MAVLINK_CHANNELS = 3
"""ArduPilot's SITL has MAVLink on SERIAL0-2, so MAV1_* .. MAV3_* always exist."""
STREAM_RATE_GROUPS = (
    "RAW_SENS",
    "EXT_STAT",
    "RC_CHAN",
    "RAW_CTRL",
    "POSITION",
    "EXTRA1",
    "EXTRA2",
    "EXTRA3",
    "PARAMS",
    "ADSB",
)
"""GCS_MAVLINK's stream-rate parameters, MAVn_<group> (Hz, 0 = off), in ``streams`` order."""
PAPER_VEHICLE_AUTOPILOT = {"angle_max_deg": 45.0, "mot_thst_hover": 0.54, "mot_hover_learn": 0}
"""``autopilot`` overrides of the scenarios flown with the paper's 1.05 kg vehicle (the
demo and the tests built on it), not the fake's defaults (ArduCopter's): ANGLE_MAX 45 deg
as in ``config/vehicles/paper-quad.yaml``, so LAND holds m g tan(45) = 10.3 N and the
capacity-relative wind alarm sits at 6.5 N; MOT_THST_HOVER 0.54 against the plant's true
0.49, and never learned, so a companion that trusts the reported hover throttle is caught."""


@dataclass
class Parameter:
    name: str
    param_type: int
    value: float
    minimum: float
    maximum: float

    def coerce(self, value: float) -> float:
        value = min(self.maximum, max(self.minimum, float(value)))
        return float(round(value)) if self.param_type in INT_TYPES else value


def stream_rate_name(channel: int, group: str) -> str:
    """MAVn_<group> of MAVLink channel ``channel`` (0 = SERIAL0 = MAV1_*)."""
    return f"MAV{channel + 1}_{group}"


class ParameterTable:
    """Ordered name -> :class:`Parameter`, with change listeners."""

    def __init__(self, params: list[Parameter]):
        self._params = {p.name: p for p in params}
        self._names = [p.name for p in params]
        self._listeners: dict[str, list[Callable[[float], None]]] = {}

    def add(self, param: Parameter) -> None:
        """A parameter that appears at run time (an ArduPilot script's ``param:add_param``)."""
        if param.name not in self._params:
            self._params[param.name] = param
            self._names.append(param.name)

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: str) -> bool:
        return name in self._params

    def names(self) -> list[str]:
        return list(self._names)

    def get(self, name: str) -> float:
        return self._params[name].value

    def entry(self, name: str) -> Parameter | None:
        return self._params.get(name)

    def index_of(self, name: str) -> int:
        return self._names.index(name)

    def by_index(self, index: int) -> Parameter | None:
        return self._params[self._names[index]] if 0 <= index < len(self._names) else None

    def on_change(self, name: str, listener: Callable[[float], None]) -> None:
        self._listeners.setdefault(name, []).append(listener)

    def set(self, name: str, value: float) -> Parameter | None:
        """Set a parameter (constrained); None if unknown or ``value`` is not finite."""
        param = self._params.get(name)
        if param is None or not math.isfinite(value):
            return None
        new = param.coerce(value)
        old, param.value = param.value, new
        if new != old:
            logger.info("parameter %s = %g (was %g)", name, new, old)
            for listener in self._listeners.get(name, ()):
                listener(new)
        return param


class AutopilotParameters(ParameterTable):
    """ArduCopter's parameters that the fake firmware honours, seeded from ``config.autopilot``.

    ``wind`` gives the initial SIM_WIND_* values: (speed m/s, from-direction deg,
    turbulence m/s, force N, force direction deg). ``mavlink_channels`` MAVn_* stream-rate
    sets are listed (one per link, at least SITL's three).

    Names, types and defaults are ArduCopter 4.7's where the firmware has the parameter
    (MAV_SYSID, not 3.x-4.6's SYSID_THISMAV; MAVn_*, not SRn_*); SIM_* are SITL's
    (``libraries/SITL/SITL.cpp``), accepted and reported even where the fake's physics
    does not model them.
    """

    def __init__(
        self,
        config,
        wind: tuple[float, float, float, float, float] = (0.0, 180.0, 0.0, 0.0, 90.0),
        mavlink_channels: int = SITL_MAVLINK_CHANNELS,
    ):
        ap = config.autopilot
        speed, from_deg, turb, force_n, force_dir_deg = wind
        super().__init__(
            [
                # Reported, and settable, but like ArduPilot's they take effect after a
                # reboot, i.e. never here: the links keep config.autopilot.sysid / loop rate.
                Parameter("MAV_SYSID", INT16, ap.sysid, 1, 255),
                Parameter("SCHED_LOOP_RATE", INT16, ap.loop_rate_hz, 50, 2000),
                Parameter("GUID_OPTIONS", INT32, ap.guid_options, 0, 2**24),
                Parameter("GUID_TIMEOUT", REAL32, ap.guid_timeout_s, 0.1, 5.0),
                Parameter("ANGLE_MAX", INT16, ap.angle_max_deg * 100.0, 1000, 8000),
                Parameter("ATC_ANGLE_BOOST", INT8, 1, 0, 1),
                Parameter("LAND_SPEED", INT16, ap.land_speed_m_s * 100.0, 30, 200),
                Parameter("LAND_SPEED_HIGH", INT16, ap.land_speed_high_m_s * 100.0, 0, 2500),
                Parameter("LAND_ALT_LOW", INT16, ap.land_alt_low_m * 100.0, 100, 10000),
                Parameter("DISARM_DELAY", INT8, ap.disarm_delay_s, 0, 127),
                Parameter("WPNAV_SPEED", REAL32, ap.wpnav_speed_m_s * 100.0, 20, 2000),
                Parameter("WPNAV_ACCEL", REAL32, ap.wpnav_accel_m_s2 * 100.0, 50, 500),
                Parameter("WPNAV_SPEED_UP", REAL32, ap.wpnav_speed_up_m_s * 100.0, 10, 1000),
                Parameter("WPNAV_SPEED_DN", REAL32, ap.wpnav_speed_dn_m_s * 100.0, 10, 500),
                Parameter("WPNAV_ACCEL_Z", REAL32, ap.wpnav_accel_z_m_s2 * 100.0, 50, 500),
                Parameter("RTL_ALT", INT32, ap.rtl_alt_m * 100.0, 0, 300000),
                Parameter("MOT_THST_HOVER", REAL32, ap.mot_thst_hover, 0.125, 0.6875),
                Parameter("MOT_THST_EXPO", REAL32, ap.mot_thst_expo, 0.0, 0.95),
                Parameter("MOT_SPOOL_TIME", REAL32, ap.spool_time_s, 0.0, 2.0),
                Parameter("MOT_HOVER_LEARN", INT8, ap.mot_hover_learn, 0, 2),
                # Reported with ArduCopter's defaults, not modelled: the plant's thrust curve
                # starts at zero (sim.thrust_expo), there is no spin-up threshold.
                Parameter("MOT_SPIN_ARM", REAL32, 0.10, 0.0, 0.2),
                Parameter("MOT_SPIN_MIN", REAL32, 0.15, 0.0, 0.3),
                Parameter("MOT_SPIN_MAX", REAL32, 0.95, 0.9, 1.0),
                Parameter("ARMING_CHECK", INT32, 1, 0, 2**20),
                Parameter("FS_EKF_THRESH", REAL32, ap.fs_ekf_thresh, 0.6, 1.0),
                Parameter("SIM_WIND_SPD", REAL32, speed, 0.0, 50.0),
                Parameter("SIM_WIND_DIR", REAL32, from_deg % 360.0, 0.0, 360.0),
                Parameter("SIM_WIND_TURB", REAL32, turb, 0.0, 20.0),
                # SITL's wind shape, gust filter and GPS glitch: present with SITL's defaults
                # (SIM_WIND_T 0 = square-root height profile below SIM_WIND_T_ALT).
                Parameter("SIM_WIND_T", INT8, 0, 0, 2),
                Parameter("SIM_WIND_T_ALT", REAL32, 60.0, 0.0, 1000.0),
                Parameter("SIM_WIND_T_COEF", REAL32, 0.01, 0.0, 1.0),
                Parameter("SIM_WIND_TC", REAL32, 5.0, 0.0, 100.0),
                Parameter("SIM_WIND_DIR_Z", REAL32, 0.0, -90.0, 90.0),
                Parameter("SIM_GPS1_GLTCH_X", REAL32, 0.0, -1e4, 1e4),
                Parameter("SIM_GPS1_GLTCH_Y", REAL32, 0.0, -1e4, 1e4),
                Parameter("SIM_GPS1_GLTCH_Z", REAL32, 0.0, -1e4, 1e4),
                # Not ArduPilot's: the paper's wind as a force (docs/method.md#plant), N and the
                # direction the force pushes toward (deg true), both simulator inputs.
                Parameter("SIM_WIND_FORCE", REAL32, force_n, 0.0, 50.0),
                Parameter("SIM_WIND_FDIR", REAL32, force_dir_deg % 360.0, 0.0, 360.0),
            ]
            + [
                Parameter(stream_rate_name(channel, group), INT16, 0, 0, 50)
                for channel in range(max(SITL_MAVLINK_CHANNELS, mavlink_channels))
                for group in STREAM_RATE_GROUPS
            ]
        )

    # --- SI accessors (what the firmware uses) ---------------------------------------

    @property
    def guid_options(self) -> int:
        return int(self.get("GUID_OPTIONS"))

    @property
    def thrust_as_thrust(self) -> bool:
        """GUID_OPTIONS bit 3: SET_ATTITUDE_TARGET.thrust is collective thrust."""
        return bool(self.guid_options & 8)

    @property
    def guid_timeout_s(self) -> float:
        return max(self.get("GUID_TIMEOUT"), 0.1)

    @property
    def angle_max_deg(self) -> float:
        return self.get("ANGLE_MAX") / 100.0

    @property
    def angle_boost(self) -> bool:
        return self.get("ATC_ANGLE_BOOST") >= 1

    @property
    def land_speed_m_s(self) -> float:
        return self.get("LAND_SPEED") / 100.0

    @property
    def land_speed_high_m_s(self) -> float:
        high = self.get("LAND_SPEED_HIGH") / 100.0
        return high if high > 0.0 else self.wpnav_speed_dn_m_s

    @property
    def land_alt_low_m(self) -> float:
        return self.get("LAND_ALT_LOW") / 100.0

    @property
    def disarm_delay_s(self) -> float:
        return self.get("DISARM_DELAY")

    @property
    def wpnav_speed_m_s(self) -> float:
        return self.get("WPNAV_SPEED") / 100.0

    @property
    def wpnav_accel_m_s2(self) -> float:
        return self.get("WPNAV_ACCEL") / 100.0

    @property
    def wpnav_speed_up_m_s(self) -> float:
        return self.get("WPNAV_SPEED_UP") / 100.0

    @property
    def wpnav_speed_dn_m_s(self) -> float:
        return self.get("WPNAV_SPEED_DN") / 100.0

    @property
    def wpnav_accel_z_m_s2(self) -> float:
        return self.get("WPNAV_ACCEL_Z") / 100.0

    @property
    def rtl_alt_m(self) -> float:
        return self.get("RTL_ALT") / 100.0

    @property
    def hover_throttle_reported(self) -> float:
        return self.get("MOT_THST_HOVER")

    def learn_hover_throttle(self, throttle: float, dt: float) -> None:
        """AP_MotorsMulticopter::update_throttle_hover: MOT_THST_HOVER follows the throttle
        (time constant AP_MOTORS_THST_HOVER_TC = 10 s), silently, like the real one."""
        entry = self.entry("MOT_THST_HOVER")
        learned = entry.value + dt / (dt + HOVER_LEARN_TC_S) * (throttle - entry.value)
        entry.value = min(entry.maximum, max(entry.minimum, learned))

    @property
    def hover_learning(self) -> bool:
        return self.get("MOT_HOVER_LEARN") > 0

    @property
    def hover_learn_saves(self) -> bool:
        """MOT_HOVER_LEARN 2 (learn and save): the learned value is saved on disarm."""
        return self.get("MOT_HOVER_LEARN") >= 2

    @property
    def thrust_expo(self) -> float:
        return self.get("MOT_THST_EXPO")

    @property
    def spool_time_s(self) -> float:
        return self.get("MOT_SPOOL_TIME")

    @property
    def arming_checks_enabled(self) -> bool:
        return self.get("ARMING_CHECK") != 0

    @property
    def ekf_threshold(self) -> float:
        return self.get("FS_EKF_THRESH")
