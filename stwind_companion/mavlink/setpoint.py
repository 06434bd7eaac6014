"""SET_ATTITUDE_TARGET encoding: the only way a command reaches the vehicle (docs/arducopter.md#set_attitude_target).

An :class:`~stwind_companion.control.types.AttitudeThrustCommand` (ZYX Euler NED/FRD,
thrust in N) becomes a unit quaternion (w, x, y, z) body->NED via
:mod:`stwind_companion.frames`, type_mask 7 (all three body rates ignored: ArduCopter
rejects a partial rate mask, docs/arducopter.md#set_attitude_target) and the normalized
thrust of docs/method.md#thrust-mapping through :class:`~stwind_companion.control.thrust.ThrustMapping` (linear, angle boost
accounted for, scale learned online).

Whatever the controller returns, what leaves here is finite and inside the limits: tilt
<= angle_max (the direction kept, the magnitude scaled), thrust within
[thrust_min_n, thrust_max_n] then [0, 1], yaw wrapped to [-pi, pi). A non-finite
command raises :class:`SetpointError` and is not sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stwind_companion.control import ThrustMapping, tilt_limited_attitude
from stwind_companion.control.types import AttitudeThrustCommand
from stwind_companion.frames import quaternion_from_euler, thrust_axis_ned, tilt_angle, wrap_pi

TYPE_MASK_IGNORE_BODY_RATES = 1 | 2 | 4
"""ATTITUDE_TARGET_TYPEMASK: roll, pitch and yaw rates ignored; attitude and thrust used."""


class SetpointError(ValueError):
    """A command that cannot be sent (not finite)."""


@dataclass(frozen=True, slots=True)
class AttitudeSetpoint:
    """What is sent: the limited attitude and thrust, the quaternion and the wire thrust."""

    roll: float
    pitch: float
    yaw: float
    thrust_n: float
    quaternion: tuple[float, float, float, float]
    thrust_normalized: float
    type_mask: int = TYPE_MASK_IGNORE_BODY_RATES

    @property
    def tilt(self) -> float:
        return tilt_angle(self.roll, self.pitch)


class SetpointEncoder:
    """Limits and encodes commands; ``mapping`` carries the learned thrust scale."""

    def __init__(self, mapping: ThrustMapping, angle_max_rad: float, thrust_min_n: float, thrust_max_n: float):
        self.mapping = mapping
        self.angle_max_rad = angle_max_rad
        self.thrust_min_n = thrust_min_n
        self.thrust_max_n = thrust_max_n

    @classmethod
    def from_config(cls, config, mapping: ThrustMapping) -> SetpointEncoder:
        lim = config.limits
        return cls(mapping, lim.angle_max_rad, lim.thrust_min_n, lim.thrust_max_n)

    def encode(self, cmd: AttitudeThrustCommand) -> AttitudeSetpoint:
        values = (cmd.roll, cmd.pitch, cmd.yaw, cmd.thrust_n)
        if not all(math.isfinite(v) for v in values):
            raise SetpointError(
                f"command not finite: roll {cmd.roll}, pitch {cmd.pitch}, yaw {cmd.yaw}, thrust {cmd.thrust_n}"
            )
        yaw = wrap_pi(cmd.yaw)
        roll, pitch = cmd.roll, cmd.pitch
        if tilt_angle(roll, pitch) > self.angle_max_rad:
            # Keep the thrust direction, bring its tilt down to angle_max (docs/method.md#tilt-limit).
            ex, ey, _ = thrust_axis_ned(roll, pitch, yaw)
            roll, pitch, _ = tilt_limited_attitude(-ex, -ey, 1.0, 1.0, yaw, math.sin(self.angle_max_rad))
        thrust = min(self.thrust_max_n, max(self.thrust_min_n, cmd.thrust_n))
        tilt = tilt_angle(roll, pitch)
        value = self.mapping.to_normalized(thrust, tilt)
        return AttitudeSetpoint(roll, pitch, yaw, thrust, quaternion_from_euler(roll, pitch, yaw), value)

    def produced_thrust_n(self, setpoint: AttitudeSetpoint) -> float:
        """Thrust (N) the autopilot makes from this setpoint with the current scale."""
        return self.mapping.from_normalized(setpoint.thrust_normalized, setpoint.tilt)

    def unscaled_thrust_n(self, setpoint: AttitudeSetpoint) -> float:
        """Thrust (N) the setpoint asks for under the reported hover throttle alone.

        This is what :class:`~stwind_companion.control.thrust.ThrustScaleEstimator`
        compares with the thrust the vertical dynamics show: its ratio is the scale
        itself, independent of the scale already applied (so the estimate has a fixed
        point instead of chasing its own correction).
        """
        return self.produced_thrust_n(setpoint) / self.mapping.scale


def send_setpoint(link, setpoint: AttitudeSetpoint, time_boot_ms: int) -> None:
    """SET_ATTITUDE_TARGET; ``time_boot_ms`` echoes the telemetry sample it answers."""
    link.mav.set_attitude_target_send(
        int(time_boot_ms) & 0xFFFFFFFF,
        link.target_system,
        link.target_component,
        setpoint.type_mask,
        list(setpoint.quaternion),
        0.0,
        0.0,
        0.0,
        setpoint.thrust_normalized,
    )
