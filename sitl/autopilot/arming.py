"""Arming, disarming and auto-disarm of the fake firmware (AP_Arming_Copter, motors.cpp).

MAV_CMD_COMPONENT_ARM_DISARM arms through ``AP_Arming_Copter::arm``: refused before boot
and in a mode not armable from a ground station, then (unless forced with 2989 / 21196,
or with ARMING_CHECK 0) the checks of :meth:`Arming.failures`, each reported as
"Arm: ...". A disarm in flight is refused unless forced. On the ground the motors disarm
by themselves: a landing mode ``land_detector.disarm_after_s`` after touchdown, any mode
after DISARM_DELAY (``Copter::auto_disarm_check``).
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from stwind_companion import frames

if TYPE_CHECKING:
    from sitl.autopilot.firmware import Firmware

logger = logging.getLogger(__name__)

FORCE_ARM_MAGIC = (2989.0, 21196.0)
"""param2 values that skip the pre-arm checks (AP_Arming ``ARMING_FORCE_MAGIC``)."""
FORCE_DISARM_MAGIC = 21196.0
"""param2 that disarms in flight."""


class Arming:
    """The firmware's arming state machine around ``fw.armed``.

    ``delay_s`` is ARMING_DELAY (the motors wait this long after arming before they spool
    up, s); ``landed_disarm_s`` how long a landing mode waits on the ground to disarm (s).
    """

    def __init__(self, fw: Firmware, delay_s: float, landed_disarm_s: float):
        self.fw = fw
        self.delay_s = delay_s
        self.landed_disarm_s = landed_disarm_s
        self.arm_time_s = -math.inf
        self._disarm_timer_s = 0.0

    def delay_over(self, t: float) -> bool:
        """ARMING_DELAY has passed since arming (boot time ``t``, s)."""
        return t - self.arm_time_s >= self.delay_s

    def arm(self, force: bool = False) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM param1 = 1: a MAV_RESULT."""
        fw = self.fw
        if fw.armed:
            return mavlink.MAV_RESULT_ACCEPTED
        t = fw.time_boot_s
        if not fw.booted:
            fw.text(mavlink.MAV_SEVERITY_CRITICAL, "Arm: System not initialised")
            return mavlink.MAV_RESULT_FAILED
        if not fw.flight_mode.allows_arming:
            fw.text(mavlink.MAV_SEVERITY_CRITICAL, "Arm: Mode not armable")
            return mavlink.MAV_RESULT_FAILED
        if not force and fw.params.arming_checks_enabled:
            reasons = self.failures(t)
            # AP_Arming::arm reports each failing check, prefixed "Arm: " (the periodic
            # pre-arm report says "PreArm: "), and ArduCopter's mandatory position check
            # after the general ones.
            for reason in reasons:
                fw.text(mavlink.MAV_SEVERITY_CRITICAL, f"Arm: {reason}")
            if reasons:
                return mavlink.MAV_RESULT_FAILED
        state = fw.estimate()
        fw.armed = True
        fw.plant.set_armed(True)
        self.arm_time_s = t
        fw.spool = 0.0
        self._disarm_timer_s = 0.0
        fw.home_ned = state.position_ned if fw.ekf.origin_set(t) else fw.home_ned
        fw.yaw_hold = state.yaw
        fw.enter_mode(fw.mode)
        fw.text(mavlink.MAV_SEVERITY_INFO, "Arming motors")
        return mavlink.MAV_RESULT_ACCEPTED

    def failures(self, t: float) -> list[str]:
        """The failing checks, in the firmware's order (AP_Arming_Copter::arm_checks).

        The general check reports its first failure: the EKF still initialising, then
        SITL's IMUs, which read inconsistent until they settle (measured: "Accels
        inconsistent" then "Gyros inconsistent" until ~25 s, ``autopilot.boot.arm_ready_s``),
        no altitude, EKF variance, lean. A mode that needs a position adds its own:
        "AHRS: waiting for home" before the EKF origin, "Need Position Estimate" until
        the EKF uses GPS (``mandatory_checks``).
        """
        fw = self.fw
        report = fw.ekf.report(t)
        failures = []
        state = fw.estimate()
        if not report.attitude_ok:
            failures.append("AHRS: EKF3 still initialising")
        elif not fw.ekf.arm_ready(t):
            failures.append("Gyros inconsistent")
        elif not report.altitude_ok:
            failures.append("Need Alt Estimate")
        elif report.velocity_variance > fw.params.ekf_threshold:
            failures.append("EKF variance")
        elif frames.tilt_angle(state.roll, state.pitch) > math.radians(fw.params.angle_max_deg):
            failures.append("Leaning")
        if fw.flight_mode.requires_position:
            if not fw.ekf.origin_set(t):
                failures.append("AHRS: waiting for home")
            elif not report.position_ok:
                failures.append("Need Position Estimate")
        return failures

    def disarm(self, param2: float = 0.0) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM param1 = 0: refused in flight unless forced."""
        fw = self.fw
        if not fw.armed:
            return mavlink.MAV_RESULT_ACCEPTED
        if not fw.land_complete and param2 != FORCE_DISARM_MAGIC:
            fw.text(mavlink.MAV_SEVERITY_CRITICAL, "Disarm: vehicle is flying")
            return mavlink.MAV_RESULT_FAILED
        self.disarm_now("commanded")
        return mavlink.MAV_RESULT_ACCEPTED

    def disarm_now(self, why: str) -> None:
        """Disarm (``AP_Arming::disarm``), saving a learned MOT_THST_HOVER."""
        fw = self.fw
        fw.armed = False
        fw.plant.set_armed(False)
        fw.spool = 0.0
        fw.land_detector.disarmed()
        fw.text(mavlink.MAV_SEVERITY_INFO, "Disarming motors")
        if fw.params.hover_learn_saves:
            # AP_MotorsMulticopter::save_params_on_disarm: set_and_save announces it.
            fw.saved_params.append("MOT_THST_HOVER")
        logger.info("t=%.2f disarmed (%s)", fw.time_boot_s, why)

    def auto_disarm_check(self, t: float, dt: float) -> None:
        """On the ground: a landing mode disarms after ``landed_disarm_s``, any mode after
        DISARM_DELAY (0 = never)."""
        fw = self.fw
        if not fw.armed or not fw.land_complete:
            self._disarm_timer_s = 0.0
            return
        landed_since = fw.land_detector.landed_since_s
        if fw.flight_mode.landing and landed_since is not None and t - landed_since >= self.landed_disarm_s:
            self.disarm_now("landed")
            return
        delay = fw.params.disarm_delay_s
        self._disarm_timer_s += dt
        if delay > 0.0 and self._disarm_timer_s >= delay:
            self.disarm_now("auto-disarm after DISARM_DELAY")
