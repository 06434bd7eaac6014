"""ArduCopter's throttle chain, read backwards: from what a log records to thrust.

What the logs hold and how each maps to collective thrust (from ArduPilot's source:
AC_AttitudeControl_Multi.cpp ``set_throttle_out`` / ``get_throttle_boosted``,
AP_MotorsMulticopter.cpp, AP_Motors_Thrust_Linearization.cpp, ArduCopter Log.cpp and
GCS_MAVLink_Copter.cpp):

- ``throttle_in`` (CTUN.ThI, MAVLink ATTITUDE_TARGET.thrust): the demand before angle
  boost. ``set_throttle_out`` boosts it: ``out = in * clamp(10 cos_tilt, 0, 1) /
  clamp(cos(thrust_angle), 0.1, 1)``, where ``thrust_angle`` is the angle of the
  *current* (AHRS) thrust vector from vertical (``thrust_vector_rotation_angles``
  computes it from ``attitude_body``, despite the variable name ``cos_tilt_target``),
  so the boost follows the measured tilt, not the target's.
- ``throttle_out`` (CTUN.ThO = ``motors->get_throttle()``; VFR_HUD.throttle =
  ``(int16_t)(get_throttle() * 100)``, truncated): the boosted, filtered collective in
  the mixer's *linearized* thrust units. The mixer turns it into actuator outputs with
  ``actuator = spin_min + (spin_max - spin_min) * curve^-1(thrust)``, the inverse of
  the MOT_THST_EXPO curve ``curve(c) = (1 - expo) c + expo c^2``, so the thrust produced
  is proportional to ``throttle_out`` itself: no expo curve is applied to ThO, and the
  angle boost is already inside it. MOT_THST_HOVER / CTUN.ThH is in the same units, so
  T / (m g) = ThO / ThH.
- actuator outputs (SERVO_OUTPUT_RAW / RCOU, PWM): the only place the curve and the
  spin range matter. PWM -> actuator -> ``c = (actuator - spin_min) / (spin_max -
  spin_min)`` (0 at MOT_SPIN_MIN: the model has no thrust there) -> ``curve(c)``: the
  linearized thrust of that motor; their mean over the motors is the collective
  (roll, pitch and yaw mixing cancel in the mean). This is ArduPilot's own
  ``actuator_to_thrust`` with lift_max = 1 and no battery scaling (a telemetry log does
  not carry MOTB), a constant factor the replay's thrust-scale estimate absorbs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MOTOR_FUNCTIONS = range(33, 41)
"""SERVOn_FUNCTION values of Motor1..Motor8."""


@dataclass(frozen=True)
class MotorCurve:
    """MOT_THST_EXPO, MOT_SPIN_MIN/MAX and the PWM range of the motor outputs."""

    thrust_expo: float
    spin_min: float
    spin_max: float
    pwm_min: float
    pwm_max: float

    def __post_init__(self) -> None:
        if not (
            -1.0 <= self.thrust_expo <= 1.0
            and 0.0 <= self.spin_min < self.spin_max <= 1.0
            and self.pwm_min < self.pwm_max
        ):
            raise ValueError(f"inconsistent motor parameters {self}")

    def thrust_from_pwm(self, pwm: np.ndarray) -> np.ndarray:
        """Linearized thrust (0-1) of each output from its PWM (array in, array out)."""
        actuator = (np.asarray(pwm, dtype=float) - self.pwm_min) / (self.pwm_max - self.pwm_min)
        c = np.clip((actuator - self.spin_min) / (self.spin_max - self.spin_min), 0.0, 1.0)
        return (1.0 - self.thrust_expo) * c + self.thrust_expo * c * c


def vfr_hud_throttle_out(percent: np.ndarray) -> np.ndarray:
    """VFR_HUD.throttle (int percent, truncated by the firmware) -> throttle_out (0-1).

    The cast truncates, so the mean of the true value lies half a percent above.
    """
    return (np.asarray(percent, dtype=float) + 0.5) / 100.0
