"""What the fake autopilot streams, per link: ArduCopter's stream groups and the schedules.

Nothing but HEARTBEAT streams until a client asks (docs/arducopter.md#telemetry-and-streams):
MAV_CMD_SET_MESSAGE_INTERVAL sets one message's interval on its link, REQUEST_DATA_STREAM
a group's rate (the MAVn_<group> parameter of that link). Times are sim time.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

# REQUEST_DATA_STREAM groups: ArduCopter's stream tables (ArduCopter/GCS_MAVLink_Copter.cpp
# STREAM_* ap_message lists) as far as the fake builds the messages. Left out, seen on
# the real SITL: SCALED_IMU2/3, SCALED_PRESSURE2 (second sensors), SIMSTATE,
# ESC_TELEMETRY_1_TO_4, TERRAIN_REQUEST/REPORT.
STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    mavlink.MAV_DATA_STREAM_RAW_SENSORS: (mavlink.MAVLINK_MSG_ID_RAW_IMU, mavlink.MAVLINK_MSG_ID_SCALED_PRESSURE),
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: (
        mavlink.MAVLINK_MSG_ID_SYS_STATUS,
        mavlink.MAVLINK_MSG_ID_POWER_STATUS,
        mavlink.MAVLINK_MSG_ID_MEMINFO,
        mavlink.MAVLINK_MSG_ID_MISSION_CURRENT,
        mavlink.MAVLINK_MSG_ID_GPS_RAW_INT,
        mavlink.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT,
    ),
    mavlink.MAV_DATA_STREAM_RC_CHANNELS: (mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, mavlink.MAVLINK_MSG_ID_RC_CHANNELS),
    mavlink.MAV_DATA_STREAM_RAW_CONTROLLER: (),
    mavlink.MAV_DATA_STREAM_POSITION: (
        mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
        mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    ),
    mavlink.MAV_DATA_STREAM_EXTRA1: (mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_AHRS2),
    mavlink.MAV_DATA_STREAM_EXTRA2: (mavlink.MAVLINK_MSG_ID_VFR_HUD,),
    mavlink.MAV_DATA_STREAM_EXTRA3: (
        mavlink.MAVLINK_MSG_ID_AHRS,
        mavlink.MAVLINK_MSG_ID_SYSTEM_TIME,
        mavlink.MAVLINK_MSG_ID_WIND,
        mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT,
        mavlink.MAVLINK_MSG_ID_VIBRATION,
        mavlink.MAVLINK_MSG_ID_BATTERY_STATUS,
    ),
}
STREAM_RATE_GROUP = {
    mavlink.MAV_DATA_STREAM_RAW_SENSORS: "RAW_SENS",
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: "EXT_STAT",
    mavlink.MAV_DATA_STREAM_RC_CHANNELS: "RC_CHAN",
    mavlink.MAV_DATA_STREAM_RAW_CONTROLLER: "RAW_CTRL",
    mavlink.MAV_DATA_STREAM_POSITION: "POSITION",
    mavlink.MAV_DATA_STREAM_EXTRA1: "EXTRA1",
    mavlink.MAV_DATA_STREAM_EXTRA2: "EXTRA2",
    mavlink.MAV_DATA_STREAM_EXTRA3: "EXTRA3",
}
"""The MAVn_<group> parameter a REQUEST_DATA_STREAM of each group sets (on its own link)."""
MAX_STREAM_RATE_HZ = 50.0
"""SRn_* / MAVn_* stream rates are capped at 50 Hz."""
MAX_INTERVAL_S = 60.0
DEFAULT_INTERVALS_S = {mavlink.MAVLINK_MSG_ID_HEARTBEAT: 1.0}


class StreamSchedule:
    """Per-link message intervals (sim time); HEARTBEAT on by default, the rest off."""

    def __init__(self, defaults_s: dict[int, float], start_s: float):
        self.defaults_s = defaults_s
        self.intervals_s: dict[int, float] = dict(defaults_s)
        self.next_due_s: dict[int, float] = {msg_id: start_s for msg_id in defaults_s}

    def set_interval(self, msg_id: int, interval_s: float | None, now_s: float) -> None:
        """``None`` stops the message; the first one goes out at once."""
        if interval_s is None:
            self.intervals_s.pop(msg_id, None)
            self.next_due_s.pop(msg_id, None)
            return
        interval_s = min(MAX_INTERVAL_S, interval_s)
        self.intervals_s[msg_id] = interval_s
        self.next_due_s[msg_id] = now_s

    def reset_to_default(self, msg_id: int, now_s: float) -> None:
        self.set_interval(msg_id, self.defaults_s.get(msg_id), now_s)

    def interval_us(self, msg_id: int) -> int:
        """MESSAGE_INTERVAL's interval_us: -1 when not streamed."""
        interval = self.intervals_s.get(msg_id)
        return -1 if interval is None else int(round(interval * 1e6))

    def due(self, now_s: float) -> list[int]:
        """Message ids due now; their next time is advanced by one interval."""
        out = []
        eps = 1e-9
        for msg_id, due_s in self.next_due_s.items():
            if due_s <= now_s + eps:
                out.append(msg_id)
                interval = self.intervals_s[msg_id]
                nxt = due_s + interval
                self.next_due_s[msg_id] = nxt if nxt > now_s + eps else now_s + interval
        return out
