"""The fake firmware's EKF status: start-up timeline, unhealthy spells, GPS glitches.

There is no filter here: the plant's state estimate is what the "EKF" outputs. What is
modelled is what a companion can see of an EKF (reference section 5, observed section):

- the start-up timeline (``config.autopilot.boot``, measured on ArduCopter 4.7-dev SITL):
  UNINITIALIZED (0x400) until the attitude is initialised, then attitude, velocity and
  vertical position in constant-position mode (0xa7), then the full GPS solution
  (0x33f: 1|2|4|8|16|32|256|512) once "EKF3 IMU0 is using GPS";
- an EKF-unhealthy spell (fault injection): velocity and position variances above
  FS_EKF_THRESH and the horizontal flags cleared, so arming, GUIDED and the built-in
  position controller lose their position and ArduCopter's EKF failsafe fires after 1 s;
- a GPS glitch (fault injection): the reported position jumps by an offset and the
  GPS_GLITCHING flag (32768) is set for the window.
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

FLAGS_UNINITIALIZED = mavlink.EKF_UNINITIALIZED
FLAGS_NO_POSITION = (
    mavlink.EKF_ATTITUDE | mavlink.EKF_VELOCITY_HORIZ | mavlink.EKF_VELOCITY_VERT | mavlink.EKF_POS_VERT_ABS | mavlink.EKF_CONST_POS_MODE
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

    def __init__(self, boot, faults, skip_boot: bool = False):
        self.boot = boot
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
        if self.glitching(t):
            flags |= mavlink.EKF_GPS_GLITCHING
        return EkfReport(flags, var, var, 0.5 * var, HEALTHY_VARIANCE)

    def position_offset(self, t: float) -> tuple[float, float, float]:
        return self.glitch_offset_m if self.glitching(t) else (0.0, 0.0, 0.0)

    def new_announcements(self, t: float) -> list[tuple[int, str]]:
        """Boot STATUSTEXTs whose time has come since the last call, in order."""
        out = []
        while self._announced < len(self._texts) and t >= getattr(self.boot, self._texts[self._announced][0]):
            _, severity, text = self._texts[self._announced]
            out.append((severity, text))
            self._announced += 1
        return out


def _window(start_s: float, duration_s: float) -> tuple[float, float] | None:
    return (start_s, start_s + duration_s) if duration_s > 0.0 else None


def _inside(window: tuple[float, float] | None, t: float) -> bool:
    return window is not None and window[0] <= t < window[1]
