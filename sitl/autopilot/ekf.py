"""The fake firmware's EKF status: start-up timeline, unhealthy spells, GPS glitches.

There is no filter here: the plant's state estimate is what the "EKF" outputs. What is
modelled is what a companion can see of an EKF (docs/arducopter.md#telemetry-and-streams):

- the start-up timeline (``config.autopilot.boot``, measured on ArduCopter 4.7-dev SITL):
  UNINITIALIZED (0x400) until the attitude is initialised, then attitude, velocity and
  vertical position in constant-position mode (0xa7), then the full GPS solution
  (0x33f: 1|2|4|8|16|32|256|512) once "EKF3 IMU0 is using GPS";
- an EKF-unhealthy spell (fault injection): velocity and position variances above
  FS_EKF_THRESH and the horizontal flags cleared, so arming, GUIDED and the built-in
  position controller lose their position and ArduCopter's EKF failsafe fires after 1 s;
- a GPS glitch (fault injection): the reported position jumps by an offset and the
  GPS_GLITCHING flag (32768) is set for the window;
- SITL's own GPS glitch, SIM_GPS1_GLTCH_X/Y/Z (:class:`SimGpsGlitch`): the GPS reports
  a position offset in degrees of latitude / longitude and metres of altitude
  (``libraries/SITL/SIM_GPS.cpp`` adds them to the fix as they are), and the EKF makes
  of it what EKF3's GPS innovation gate makes of it.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

FLAGS_UNINITIALIZED = mavlink.EKF_UNINITIALIZED
FLAGS_NO_POSITION = (
    mavlink.EKF_ATTITUDE
    | mavlink.EKF_VELOCITY_HORIZ
    | mavlink.EKF_VELOCITY_VERT
    | mavlink.EKF_POS_VERT_ABS
    | mavlink.EKF_CONST_POS_MODE
)
FLAGS_GPS = (
    mavlink.EKF_ATTITUDE
    | mavlink.EKF_VELOCITY_HORIZ
    | mavlink.EKF_VELOCITY_VERT
    | mavlink.EKF_POS_HORIZ_REL
    | mavlink.EKF_POS_HORIZ_ABS
    | mavlink.EKF_POS_VERT_ABS
    | mavlink.EKF_PRED_POS_HORIZ_REL
    | mavlink.EKF_PRED_POS_HORIZ_ABS
)
FLAGS_UNHEALTHY = mavlink.EKF_ATTITUDE | mavlink.EKF_VELOCITY_VERT | mavlink.EKF_POS_VERT_ABS
EKF_FAILSAFE_DELAY_S = 1.0
"""ekf_check.cpp: the variance must stay above FS_EKF_THRESH this long (EKF_CHECK_ITERATIONS_MAX at 10 Hz)."""

HEALTHY_VARIANCE = 0.02
UNHEALTHY_VARIANCE = 1.5


@dataclass(frozen=True)
class EkfReport:
    """One EKF_STATUS_REPORT's worth of state."""

    flags: int
    velocity_variance: float
    pos_horiz_variance: float
    pos_vert_variance: float
    compass_variance: float

    @property
    def attitude_ok(self) -> bool:
        return bool(self.flags & mavlink.EKF_ATTITUDE)

    @property
    def altitude_ok(self) -> bool:
        return bool(self.flags & mavlink.EKF_POS_VERT_ABS)

    @property
    def position_ok(self) -> bool:
        return bool(self.flags & mavlink.EKF_POS_HORIZ_ABS) and bool(self.flags & mavlink.EKF_POS_HORIZ_REL)


# Announcements of the timeline, in order: (attribute of the boot config, severity, text).
BOOT_TEXTS = (
    ("ready_s", mavlink.MAV_SEVERITY_INFO, "ArduPilot Ready"),
    ("ekf_attitude_s", mavlink.MAV_SEVERITY_INFO, "EKF3 IMU0 initialised"),
    ("gps_detected_s", mavlink.MAV_SEVERITY_INFO, "GPS 1: detected u-blox"),
    ("ekf_origin_s", mavlink.MAV_SEVERITY_INFO, "EKF3 IMU0 origin set"),
    ("ekf_position_s", mavlink.MAV_SEVERITY_INFO, "EKF3 IMU0 is using GPS"),
)


class EkfTimeline:
    """EKF state as a function of boot time, plus injected faults (see module docstring).

    ``skip_boot`` starts with the timeline complete (a vehicle that starts in the air).
    """

    def __init__(self, boot, faults, skip_boot: bool = False, home_lat_deg: float = 0.0):
        self.boot = boot
        self.sim_glitch = SimGpsGlitch(home_lat_deg)
        self.unhealthy_window = _window(faults.ekf_unhealthy_start_s, faults.ekf_unhealthy_duration_s)
        self.glitch_window = _window(faults.gps_glitch_start_s, faults.gps_glitch_duration_s)
        self.glitch_offset_m = tuple(faults.gps_glitch_offset_m)
        self.skip_boot = skip_boot
        self._texts = sorted(BOOT_TEXTS, key=lambda entry: getattr(boot, entry[0]))
        self._announced = len(BOOT_TEXTS) if skip_boot else 0

    def _reached(self, name: str, t: float) -> bool:
        return self.skip_boot or t >= getattr(self.boot, name)

    def booted(self, t: float) -> bool:
        return self._reached("ready_s", t)

    def origin_set(self, t: float) -> bool:
        return self._reached("ekf_origin_s", t)

    def gps_fix(self, t: float) -> bool:
        return self._reached("gps_detected_s", t)

    def arm_ready(self, t: float) -> bool:
        """Non-position pre-arm checks (AHRS, alt estimate, sensors) pass."""
        return self._reached("arm_ready_s", t)

    def unhealthy(self, t: float) -> bool:
        return _inside(self.unhealthy_window, t)

    def glitching(self, t: float) -> bool:
        return _inside(self.glitch_window, t)

    def start_unhealthy_spell(self, t: float, duration_s: float) -> None:
        self.unhealthy_window = _window(t, duration_s)

    def start_gps_glitch(self, t: float, duration_s: float, offset_m: tuple[float, float, float]) -> None:
        self.glitch_window = _window(t, duration_s)
        self.glitch_offset_m = tuple(float(c) for c in offset_m)

    def report(self, t: float) -> EkfReport:
        if not self._reached("ekf_attitude_s", t):
            return EkfReport(FLAGS_UNINITIALIZED, 0.0, 0.0, 0.0, 0.0)
        if self.unhealthy(t):
            flags, var = FLAGS_UNHEALTHY, UNHEALTHY_VARIANCE
        elif self._reached("ekf_position_s", t):
            flags, var = FLAGS_GPS, HEALTHY_VARIANCE
        else:
            flags, var = FLAGS_NO_POSITION, HEALTHY_VARIANCE
        pos_var = var
        if self.glitching(t) or self.sim_glitch.glitching:
            flags |= mavlink.EKF_GPS_GLITCHING
        if flags & mavlink.EKF_POS_HORIZ_ABS:
            pos_var = max(var, self.sim_glitch.test_ratio)
        return EkfReport(flags, var, pos_var, 0.5 * var, HEALTHY_VARIANCE)

    def position_offset(self, t: float) -> tuple[float, float, float]:
        """The EKF position's offset from the plant's estimate (both glitches)."""
        fault = self.glitch_offset_m if self.glitching(t) else (0.0, 0.0, 0.0)
        e = self.sim_glitch.estimate_offset_m
        return (fault[0] + e[0], fault[1] + e[1], fault[2])

    def gps_offset(self, t: float) -> tuple[float, float, float]:
        """The GPS fix's offset from the truth (both glitches), m NED."""
        fault = self.glitch_offset_m if self.glitching(t) else (0.0, 0.0, 0.0)
        sim = self.sim_glitch.gps_offset_m
        return (fault[0] + sim[0], fault[1] + sim[1], fault[2] + sim[2])

    def new_announcements(self, t: float) -> list[tuple[int, str]]:
        """Boot STATUSTEXTs whose time has come since the last call, in order."""
        out = []
        while self._announced < len(self._texts) and t >= getattr(self.boot, self._texts[self._announced][0]):
            _, severity, text = self._texts[self._announced]
            out.append((severity, text))
            self._announced += 1
        return out


EARTH_RADIUS_M = 6378100.0
"""RADIUS_OF_EARTH (AP_Math/location.h): degrees of latitude to metres."""
GPS_GATE_M = 3.75
"""The horizontal innovation at which EKF3 rejects GPS: EK3_POS_I_GATE's 5 sigma of its
innovation variance. Measured on the real SITL: EKF_STATUS_REPORT.pos_horiz_variance (the
test ratio, sqrt(innovation^2 / (gate^2 variance))) reads 1.33 for a 5.0 m glitch and 0.12
for a 0.43 m innovation, so ratio = innovation / 3.75 m; 1 m is fused, 5 m rejected."""
GPS_FUSE_TIME_S = 0.46
"""Measured: a 1 m glitch moves LOCAL_POSITION_NED 57 % of the way in 0.5 s, 86 % in 1 s,
96 % in 1.5 s: first order, 0.46 s, after the GPS lag."""
GPS_LAG_S = 0.1
"""SIM_GPS_LAG_MS 100: the EKF sees a fix this late (the fit's 0.11 s dead time)."""
GPS_RETRY_S = 10.0
"""NavEKF3 gpsRetryTimeNoTAS_ms: rejected this long, the EKF resets its position to the
GPS (measured: a 5 m glitch held 14 s, LOCAL_POSITION_NED jumps 5.0 m at 10.0 s)."""
GLITCH_FLAG_DELAY_S = 1.2
"""Measured: "GPS Glitch or Compass error" 1.3 s after a rejected glitch is set (1.2 s
after the EKF first sees it: EKF3's GPS quality check filters the test ratio),
GPS_GLITCHING in EKF_STATUS_REPORT with it."""
GLITCH_CLEAR_S = 10.0
"""Measured: "Glitch cleared" 10 s after the innovations pass again (2 s glitch: cleared
12.1 s after it began); the flag stays set until then."""


class SimGpsGlitch:
    """SIM_GPS1_GLTCH_X/Y/Z: the GPS's offset and the EKF's response to it.

    The EKF's horizontal estimate carries an offset of its own, ``estimate_offset_m``,
    that follows the GPS offset through EKF3's innovation gate: an innovation (GPS offset
    minus estimate offset) inside ``GPS_GATE_M`` is fused (first order,
    ``GPS_FUSE_TIME_S``); outside it GPS is rejected and the estimate holds, the glitch
    flag rises after ``GLITCH_FLAG_DELAY_S``, and after ``GPS_RETRY_S`` of rejection the
    estimate resets onto the GPS in one step (returned by :meth:`update`, so the
    position controller can move its target with it, ``AC_PosControl::handle_ekf_xy_reset``).
    The altitude offset is the GPS's only: EKF3 takes its height from the barometer.
    """

    def __init__(self, home_lat_deg: float):
        self._cos_lat = math.cos(math.radians(home_lat_deg))
        self.degrees = [0.0, 0.0, 0.0]  # SIM_GPS1_GLTCH_X (deg lat), _Y (deg lon), _Z (m alt)
        self.estimate_offset_m = [0.0, 0.0]
        self.test_ratio = 0.0
        self.glitching = False
        self._rejected_since: float | None = None
        self._passing_since: float | None = 0.0
        self._fixes: collections.deque[tuple[float, tuple[float, float, float]]] = collections.deque()

    def attach(self, params) -> None:
        """Follow SIM_GPS1_GLTCH_X/Y/Z where the parameter table has them."""
        for i, axis in enumerate("XYZ"):
            name = f"SIM_GPS1_GLTCH_{axis}"
            if name in params:
                params.on_change(name, lambda v, i=i: self.degrees.__setitem__(i, float(v)))
                self.degrees[i] = params.get(name)

    @property
    def gps_offset_m(self) -> tuple[float, float, float]:
        """The GPS fix's offset from the truth, m NED."""
        k = math.radians(1.0) * EARTH_RADIUS_M
        return (self.degrees[0] * k, self.degrees[1] * k * self._cos_lat, -self.degrees[2])

    def update(self, t: float, dt: float) -> tuple[list[tuple[int, str]], tuple[float, float] | None]:
        """One EKF step: (STATUSTEXTs, the position reset (north, east m) if one happened)."""
        fixes = self._fixes
        fixes.append((t, self.gps_offset_m))
        while len(fixes) > 1 and fixes[1][0] <= t - GPS_LAG_S:
            fixes.popleft()
        gps = fixes[0][1]
        e = self.estimate_offset_m
        innovation = (gps[0] - e[0], gps[1] - e[1])
        size = math.hypot(*innovation)
        self.test_ratio = size / GPS_GATE_M
        texts: list[tuple[int, str]] = []
        reset = None
        if self.test_ratio <= 1.0:
            k = 1.0 - math.exp(-dt / GPS_FUSE_TIME_S)
            e[0] += k * innovation[0]
            e[1] += k * innovation[1]
            self._rejected_since = None
            if self._passing_since is None:
                self._passing_since = t
        else:
            self._passing_since = None
            if self._rejected_since is None:
                self._rejected_since = t
            if t - self._rejected_since >= GPS_RETRY_S:
                reset = innovation
                e[0], e[1] = gps[0], gps[1]
                self._rejected_since = None
                texts.append((mavlink.MAV_SEVERITY_INFO, "EKF3 IMU0 reset position to GPS"))
        if not self.glitching and self._rejected_since is not None and t - self._rejected_since >= GLITCH_FLAG_DELAY_S:
            self.glitching = True
            texts.append((mavlink.MAV_SEVERITY_CRITICAL, "GPS Glitch or Compass error"))
        elif self.glitching and self._passing_since is not None and t - self._passing_since >= GLITCH_CLEAR_S:
            self.glitching = False
            texts.append((mavlink.MAV_SEVERITY_CRITICAL, "Glitch cleared"))
        return texts, reset


def _window(start_s: float, duration_s: float) -> tuple[float, float] | None:
    return (start_s, start_s + duration_s) if duration_s > 0.0 else None


def _inside(window: tuple[float, float] | None, t: float) -> bool:
    return window is not None and window[0] <= t < window[1]
