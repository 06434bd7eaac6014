"""The fake firmware's land detector (ArduCopter/land_detector.cpp).

``Copter::update_land_detector`` on the throttle the firmware demanded: once the motors
run at full spool, the vehicle counts as landed after ``land_detector.trigger_s`` of
throttle low (vertical thrust under a fraction of the weight), no acceleration (the
low-passed velocity derivative), slow descent and upright. Disarmed it is always landed;
a take-off clears it. The acceleration filter is also what a take-off from the ground
watches for the vehicle lifting off.
"""

from __future__ import annotations

import logging
import math

from stwind_companion.control import VehicleState

logger = logging.getLogger(__name__)

LAND_ACCEL_FILTER_HZ = 1.0
"""LAND_DETECTOR_ACCEL_LPF_CUTOFF (land_detector.cpp)."""
LAND_MAYBE_S = 0.2
"""LAND_DETECTOR_MAYBE_TRIGGER_SEC: land_complete_maybe after this long of the checks."""


class LandDetector:
    """``ap.land_complete`` and what decides it.

    ``config`` is ``autopilot.land_detector`` (thresholds in SI, lean in degrees),
    ``weight_n`` the vehicle's weight and ``max_thrust_n`` its true maximum thrust (N),
    which turn a throttle into a vertical thrust; ``landed`` the state at start.
    """

    def __init__(self, config, weight_n: float, max_thrust_n: float, landed: bool):
        self.config = config
        self.weight_n = weight_n
        self.max_thrust_n = max_thrust_n
        self.land_complete = landed
        self.accel_filt = [0.0, 0.0, 0.0]
        """The vehicle's acceleration (m/s^2 NED), low-passed at LAND_ACCEL_FILTER_HZ."""
        self.landed_since_s: float | None = None
        self._count_s = 0.0
        self._v_prev: tuple[float, float, float] | None = None

    @property
    def maybe_landed(self) -> bool:
        """``land_complete_maybe``: the checks have held for LAND_MAYBE_S."""
        return self._count_s >= LAND_MAYBE_S

    def update_accel(self, state: VehicleState, dt: float) -> None:
        """The filtered acceleration from the EKF's velocity, once per loop."""
        v = state.velocity_ned
        if self._v_prev is not None:
            alpha = 1.0 - math.exp(-2.0 * math.pi * LAND_ACCEL_FILTER_HZ * dt)
            for i in range(3):
                self.accel_filt[i] += alpha * ((v[i] - self._v_prev[i]) / dt - self.accel_filt[i])
        self._v_prev = v

    def update(
        self, t: float, state: VehicleState, armed: bool, spooled_up: bool, throttle_out: float, tilt: float, dt: float
    ) -> None:
        """One loop at boot time ``t`` (s) on the throttle demanded and the target's tilt (rad)."""
        if not armed:
            self.land_complete = True
            return
        if not spooled_up:
            return
        if self.land_complete:
            if self.landed_since_s is None:
                self.landed_since_s = t
            return
        cfg = self.config
        vertical_thrust_n = throttle_out * self.max_thrust_n * math.cos(tilt)
        throttle_low = vertical_thrust_n < cfg.throttle_low_fraction_of_hover * self.weight_n
        stationary = math.sqrt(sum(a * a for a in self.accel_filt)) <= cfg.max_accel_m_s2
        slow = abs(state.velocity_ned[2]) < cfg.max_climb_rate_m_s
        upright = tilt < math.radians(cfg.max_lean_deg)
        if throttle_low and stationary and slow and upright:
            self._count_s += dt
            if self._count_s >= cfg.trigger_s:
                self.land_complete = True
                self.landed_since_s = t
                logger.info("t=%.2f landed", t)
        else:
            self._count_s = 0.0

    def take_off(self) -> None:
        """Leaving the ground (``set_land_complete(false)``)."""
        self.land_complete = False
        self._count_s = 0.0
        self.landed_since_s = None

    def disarmed(self) -> None:
        """Disarmed: landed, and no landing under way to time a disarm from."""
        self.land_complete = True
        self.landed_since_s = None
