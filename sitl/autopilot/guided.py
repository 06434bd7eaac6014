"""How GUIDED reads SET_ATTITUDE_TARGET and SET_POSITION_TARGET_LOCAL_NED (docs/arducopter.md#set_attitude_target).

Pure decoding of the message fields into a target, exactly as ArduCopter's
``GCS_MAVLINK_Copter::handle_message_set_attitude_target`` and
``handle_message_set_position_target_local_ned`` read them; a message that ArduCopter
rejects decodes to a :class:`Rejected` with the reason (the GUIDED mode,
``sitl/autopilot/modes/guided.py``, then stops and holds as ``mode_guided.init(true)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from stwind_companion import frames
from stwind_companion.control.types import Vec3

# ATTITUDE_TARGET_TYPEMASK (common.xml)
BODY_ROLL_RATE_IGNORE = 1
BODY_PITCH_RATE_IGNORE = 2
BODY_YAW_RATE_IGNORE = 4
RATES_IGNORE = BODY_ROLL_RATE_IGNORE | BODY_PITCH_RATE_IGNORE | BODY_YAW_RATE_IGNORE
THROTTLE_IGNORE = 64
ATTITUDE_IGNORE = 128
QUATERNION_TOLERANCE = 1e-3

# POSITION_TARGET_TYPEMASK
POS_IGNORE = 1 | 2 | 4
VEL_IGNORE = 8 | 16 | 32
ACC_IGNORE = 64 | 128 | 256
YAW_IGNORE = 1024
YAW_RATE_IGNORE = 2048
MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_LOCAL_OFFSET_NED = 7
MAV_FRAME_BODY_NED = 8
MAV_FRAME_BODY_OFFSET_NED = 9
SUPPORTED_LOCAL_FRAMES = (
    MAV_FRAME_LOCAL_NED,
    MAV_FRAME_LOCAL_OFFSET_NED,
    MAV_FRAME_BODY_NED,
    MAV_FRAME_BODY_OFFSET_NED,
)


@dataclass(frozen=True)
class Rejected:
    reason: str


@dataclass(frozen=True)
class AttitudeTarget:
    """A decoded SET_ATTITUDE_TARGET.

    ``quaternion`` is None with ATTITUDE_IGNORE (pure body-rate control); ``body_rates``
    None when all three are ignored. With ``use_thrust`` the ``thrust`` is collective
    thrust (GUID_OPTIONS bit 3), else ``climb_rate_m_s`` (NED up positive) applies.
    """

    quaternion: tuple[float, float, float, float] | None
    body_rates: Vec3 | None
    use_thrust: bool
    thrust: float
    climb_rate_m_s: float


def decode_attitude_target(
    type_mask: int,
    q,
    body_rates: Vec3,
    thrust: float,
    thrust_as_thrust: bool,
    speed_up_m_s: float,
    speed_down_m_s: float,
) -> AttitudeTarget | Rejected:
    """SET_ATTITUDE_TARGET -> target, or the reason ArduCopter rejects it."""
    if type_mask & THROTTLE_IGNORE:
        return Rejected("THROTTLE_IGNORE set")
    rate_bits = type_mask & RATES_IGNORE
    if rate_bits not in (0, RATES_IGNORE):
        return Rejected("body rates must be all given or all ignored")
    rates = None
    if rate_bits == 0:
        rates = tuple(float(r) for r in body_rates)
        if not all(math.isfinite(r) for r in rates):
            return Rejected("non-finite body rate")
    quaternion = None
    if not type_mask & ATTITUDE_IGNORE:
        quaternion = tuple(float(c) for c in q)
        # Quaternion::is_unit_length(): |length_squared - 1| < 1e-3.
        if (
            not all(math.isfinite(c) for c in quaternion)
            or abs(frames.quaternion_norm(quaternion) ** 2 - 1.0) >= QUATERNION_TOLERANCE
        ):
            return Rejected("quaternion is not unit length")
    elif rates is None:
        return Rejected("attitude and rates both ignored")
    if not math.isfinite(thrust):
        return Rejected("non-finite thrust")
    if thrust_as_thrust:
        # ArduCopter constrains to [-1, 1]; negative thrust means none (ArduPilot issue #32849).
        return AttitudeTarget(quaternion, rates, True, min(1.0, max(0.0, thrust)), 0.0)
    t = min(1.0, max(0.0, thrust))
    if t > 0.5:
        climb = (t - 0.5) * 2.0 * speed_up_m_s
    elif t < 0.5:
        climb = -(0.5 - t) * 2.0 * speed_down_m_s
    else:
        climb = 0.0
    return AttitudeTarget(quaternion, rates, False, t, climb)


@dataclass(frozen=True)
class PositionTarget:
    """A decoded SET_POSITION_TARGET_LOCAL_NED in the local NED frame (m, m/s, m/s^2).

    Each of position / velocity / acceleration is None when ignored; ``yaw`` None keeps
    the current heading, ``yaw_rate`` None means no rate.
    """

    position_ned: Vec3 | None
    velocity_ned: Vec3 | None
    acceleration_ned: Vec3 | None
    yaw: float | None
    yaw_rate: float | None

    @property
    def kind(self) -> str:
        """ArduCopter's guided sub-mode for this combination."""
        if self.position_ned is not None and self.velocity_ned is not None:
            return "posvelaccel"
        if self.position_ned is not None:
            return "pos"
        if self.velocity_ned is not None:
            return "velaccel"
        return "accel"


def decode_position_target(
    type_mask: int,
    frame: int,
    position,
    velocity,
    acceleration,
    yaw: float,
    yaw_rate: float,
    vehicle_position_ned: Vec3,
    vehicle_yaw: float,
) -> PositionTarget | Rejected:
    """SET_POSITION_TARGET_LOCAL_NED -> target in local NED, or the reason to reject it."""
    if frame not in SUPPORTED_LOCAL_FRAMES:
        return Rejected(f"unsupported frame {frame}")
    body = frame in (MAV_FRAME_BODY_NED, MAV_FRAME_BODY_OFFSET_NED)
    offset = frame in (MAV_FRAME_LOCAL_OFFSET_NED, MAV_FRAME_BODY_NED, MAV_FRAME_BODY_OFFSET_NED)

    def vector(values, ignore_bits: int, add_offset: bool) -> Vec3 | None:
        if type_mask & ignore_bits:
            return None
        v = [float(c) for c in values]
        if not all(math.isfinite(c) for c in v):
            raise ValueError("non-finite field")
        if body:
            c, s = math.cos(vehicle_yaw), math.sin(vehicle_yaw)
            v[0], v[1] = c * v[0] - s * v[1], s * v[0] + c * v[1]
        if add_offset:
            v = [v[i] + vehicle_position_ned[i] for i in range(3)]
        return tuple(v)

    try:
        pos = vector(position, POS_IGNORE, offset)
        vel = vector(velocity, VEL_IGNORE, False)
        acc = vector(acceleration, ACC_IGNORE, False)
    except ValueError as exc:
        return Rejected(str(exc))
    if pos is not None and vel is None and acc is not None:
        return Rejected("position with acceleration but no velocity")
    if pos is None and vel is None and acc is None:
        return Rejected("everything ignored")
    target_yaw = None if type_mask & YAW_IGNORE or not math.isfinite(yaw) else frames.wrap_pi(yaw)
    target_rate = None if type_mask & YAW_RATE_IGNORE or not math.isfinite(yaw_rate) else float(yaw_rate)
    return PositionTarget(pos, vel, acc, target_yaw, target_rate)
