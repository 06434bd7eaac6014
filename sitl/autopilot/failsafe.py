"""The fake firmware's failsafes (ArduCopter/ekf_check.cpp, events.cpp).

Only the EKF failsafe is modelled: the EKF's velocity variance above FS_EKF_THRESH for
EKF_FAILSAFE_DELAY_S raises it ("EKF variance"); armed in a mode that needs a position it
switches to LAND, which then descends with no horizontal control
(``Copter::failsafe_ekf_event``); it clears when the variance is back under the threshold.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot.ekf import EKF_FAILSAFE_DELAY_S
from sitl.autopilot.modes import Mode
from sitl.autopilot.modes.land import ModeLand

if TYPE_CHECKING:
    from sitl.autopilot.firmware import Firmware


class EkfFailsafe:
    """``failsafe.ekf`` and ``Copter::ekf_check``, run once per main loop."""

    def __init__(self, fw: Firmware):
        self.fw = fw
        self.active = False
        self._bad_since_s: float | None = None

    def check(self, t: float) -> None:
        """One check at boot time ``t`` (s)."""
        fw = self.fw
        bad = fw.ekf.report(t).velocity_variance > fw.params.ekf_threshold
        if not bad:
            self._bad_since_s = None
            if self.active:
                self.active = False
                fw.text(mavlink.MAV_SEVERITY_CRITICAL, "EKF failsafe cleared")
            return
        if self._bad_since_s is None:
            self._bad_since_s = t
        if self.active or t - self._bad_since_s < EKF_FAILSAFE_DELAY_S:
            return
        self.active = True
        fw.text(mavlink.MAV_SEVERITY_CRITICAL, "EKF variance")
        if fw.armed and fw.flight_mode.requires_position:
            land = fw.enter_mode(Mode.LAND)
            assert isinstance(land, ModeLand)
            land.without_position()
            fw.text(mavlink.MAV_SEVERITY_CRITICAL, "EKF Failsafe: changed to LAND Mode")
