"""What the fake autopilot does with each received MAVLink message.

The replies follow ArduCopter (reference sections 3-5, 7 and the observed section):

- COMMAND_LONG / COMMAND_INT (addressed to us or broadcast) -> COMMAND_ACK to the sender on
  the link it came from: DO_SET_MODE (ACCEPTED / FAILED, DENIED without the custom-mode
  flag), COMPONENT_ARM_DISARM, NAV_TAKEOFF, NAV_LAND, NAV_RETURN_TO_LAUNCH,
  SET_MESSAGE_INTERVAL (DENIED for unknown ids, param3 != 0, intervals < -1 or faster than
  0.8 SCHED_LOOP_RATE), GET_MESSAGE_INTERVAL, REQUEST_MESSAGE, REQUEST_AUTOPILOT_CAPABILITIES,
  GET_HOME_POSITION; anything else UNSUPPORTED;
- SET_MODE (legacy message): changes the mode, no ACK (observed);
- SET_ATTITUDE_TARGET, SET_POSITION_TARGET_LOCAL_NED: to the firmware, no ACK;
- PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET: PARAM_VALUE (index 65535 after a
  set, sent on every link); an unknown name gets no reply;
- REQUEST_DATA_STREAM: rate of a stream group on that link;
- TIMESYNC with tc1 = 0: answered with our (sim) time;
- SETUP_SIGNING: key for every link (ignored while armed; all-zero key turns it off);
- FILE_TRANSFER_PROTOCOL: MAVFTP, the parameter file (:mod:`sitl.server.ftp`).

Everything else, and any field that makes no sense, is counted and ignored: a message
can never raise out of here (each handler is guarded by :meth:`MessageHandler.handle`).
"""

from __future__ import annotations

import collections
import logging
import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot.firmware import FORCE_ARM_MAGIC
from sitl.server.ftp import MavFtpServer

logger = logging.getLogger(__name__)

PARAM_INDEX_AFTER_SET = 65535
"""param_index of a PARAM_VALUE that answers a set or a read by name (GCS_Param.cpp: -1 as uint16)."""
MIN_INTERVAL_US = 1000
"""Intervals below 1 ms are read as 1 ms (GCS_Common.cpp) before the loop-rate check."""


class MessageHandler:
    """Dispatch for one :class:`~sitl.server.server.FakeAutopilot` (``server``)."""

    def __init__(self, server):
        self.server = server
        self.fw = server.firmware
        self.sysid = server.config.autopilot.sysid
        self.compid = server.config.autopilot.component_id
        self.ignored = collections.Counter()
        self.errors = 0
        self.setpoints = 0
        self.ftp = MavFtpServer(server)
        self._commands = {
            mavlink.MAV_CMD_DO_SET_MODE: self._cmd_set_mode,
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm,
            mavlink.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff,
            mavlink.MAV_CMD_NAV_LAND: lambda link, msg, p: self._mode_result(9),
            mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: lambda link, msg, p: self._mode_result(6),
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_set_interval,
            mavlink.MAV_CMD_GET_MESSAGE_INTERVAL: self._cmd_get_interval,
            mavlink.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: lambda link, msg, p: self._send_once(
                link, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION
            ),
            mavlink.MAV_CMD_GET_HOME_POSITION: lambda link, msg, p: self._send_once(
                link, mavlink.MAVLINK_MSG_ID_HOME_POSITION
            ),
        }
        self._messages = {
            "COMMAND_LONG": self._command_long,
            "COMMAND_INT": self._command_int,
            "SET_MODE": self._set_mode,
            "SET_ATTITUDE_TARGET": self._set_attitude_target,
            "SET_POSITION_TARGET_LOCAL_NED": self._set_position_target,
            "PARAM_REQUEST_LIST": self._param_request_list,
            "PARAM_REQUEST_READ": self._param_request_read,
            "PARAM_SET": self._param_set,
            "REQUEST_DATA_STREAM": self._request_data_stream,
            "TIMESYNC": self._timesync,
            "SETUP_SIGNING": self._setup_signing,
            "FILE_TRANSFER_PROTOCOL": self._file_transfer_protocol,
        }

    def handle(self, link, msg) -> None:
        """Act on one message; never raises (malformed input is counted)."""
        handler = self._messages.get(msg.get_type())
        if handler is None:
            self.ignored[msg.get_type()] += 1
            return
        try:
            handler(link, msg)
        except (ValueError, TypeError, ArithmeticError, KeyError, IndexError, UnicodeError) as exc:
            self.errors += 1
            logger.debug("bad %s ignored: %s", msg.get_type(), exc)

    def _for_us(self, msg, component: bool = True) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.sysid) and (not component or tc in (0, self.compid))

    # --- commands -------------------------------------------------------------------

    def _command_long(self, link, msg) -> None:
        if not self._for_us(msg):
            return
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._command(link, msg, msg.command, params)

    def _command_int(self, link, msg) -> None:
        if not self._for_us(msg):
            return
        params = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
        self._command(link, msg, msg.command, params)

    def _command(self, link, msg, command: int, params) -> None:
        fn = self._commands.get(command)
        result = mavlink.MAV_RESULT_UNSUPPORTED if fn is None else fn(link, msg, params)
        self.server.flush_texts()  # a refusal's STATUSTEXT goes out before its ACK, as on ArduCopter
        ack = self.server.telemetry.enc.command_ack_encode(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
        self.server.send(link, ack)

    def _mode_result(self, number: float) -> int:
        return mavlink.MAV_RESULT_ACCEPTED if self.fw.set_mode(int(number)) else mavlink.MAV_RESULT_FAILED

    def _cmd_set_mode(self, link, msg, p) -> int:
        base, custom = p[0], p[1]
        if not (math.isfinite(base) and math.isfinite(custom)) or not 0 <= custom < 2**32:
            return mavlink.MAV_RESULT_DENIED
        if int(base) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return self._mode_result(custom)
        return mavlink.MAV_RESULT_DENIED

    def _cmd_arm(self, link, msg, p) -> int:
        if p[0] == 1.0:
            return self.fw.arm(force=p[1] in FORCE_ARM_MAGIC)
        if p[0] == 0.0:
            return self.fw.disarm(p[1])
        return mavlink.MAV_RESULT_UNSUPPORTED

    def _cmd_takeoff(self, link, msg, p) -> int:
        return self.fw.takeoff(p[6])

    def _cmd_set_interval(self, link, msg, p) -> int:
        msg_id, interval_us, response_target = p[0], p[1], p[2]
        if not all(math.isfinite(v) for v in (msg_id, interval_us, response_target)) or response_target != 0.0:
            return mavlink.MAV_RESULT_DENIED
        msg_id = int(msg_id)
        telemetry, schedule = self.server.telemetry, self.server.schedules[link.index]
        if not telemetry.supported(msg_id):
            self.fw.text(mavlink.MAV_SEVERITY_INFO, f"No ap_message for mavlink id ({msg_id})")
            return mavlink.MAV_RESULT_DENIED
        now = self.fw.time_boot_s
        if interval_us == -1.0:
            schedule.set_interval(msg_id, None, now)
            return mavlink.MAV_RESULT_ACCEPTED
        if interval_us == 0.0:
            schedule.reset_to_default(msg_id, now)
            return mavlink.MAV_RESULT_ACCEPTED
        if interval_us < -1.0:
            return mavlink.MAV_RESULT_DENIED
        interval_s = max(interval_us, MIN_INTERVAL_US) * 1e-6
        loop_rate = self.fw.params.get("SCHED_LOOP_RATE")
        if 1.0 / interval_s > 0.8 * loop_rate:
            self.fw.text(
                mavlink.MAV_SEVERITY_WARNING,
                f"Requested rate {1.0 / interval_s:.0f}Hz too fast. Increase SCHED_LOOP_RATE",
            )
            return mavlink.MAV_RESULT_DENIED
        schedule.set_interval(msg_id, interval_s, now)
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_get_interval(self, link, msg, p) -> int:
        if not math.isfinite(p[0]) or not self.server.telemetry.supported(int(p[0])):
            return mavlink.MAV_RESULT_DENIED
        msg_id = int(p[0])
        reply = self.server.telemetry.enc.message_interval_encode(
            msg_id, self.server.schedules[link.index].interval_us(msg_id)
        )
        self.server.send(link, reply)
        return mavlink.MAV_RESULT_ACCEPTED

    def _cmd_request_message(self, link, msg, p) -> int:
        if not math.isfinite(p[0]):
            return mavlink.MAV_RESULT_DENIED
        return self._send_once(link, int(p[0]))

    def _send_once(self, link, msg_id: int) -> int:
        telemetry = self.server.telemetry
        if not telemetry.supported(msg_id):
            return mavlink.MAV_RESULT_DENIED
        messages = telemetry.build(msg_id)
        if not messages:
            return mavlink.MAV_RESULT_FAILED
        for m in messages:
            self.server.send(link, m)
        return mavlink.MAV_RESULT_ACCEPTED

    # --- flight messages --------------------------------------------------------------

    def _set_mode(self, link, msg) -> None:
        if msg.target_system == self.sysid and msg.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self.fw.set_mode(msg.custom_mode)

    def _set_attitude_target(self, link, msg) -> None:
        if not self._for_us(msg):
            return
        self._count_setpoint()
        rates = (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate)
        self.fw.attitude_target(msg.type_mask, tuple(msg.q), rates, msg.thrust)

    def _set_position_target(self, link, msg) -> None:
        if not self._for_us(msg):
            return
        self._count_setpoint()
        self.fw.position_target(
            msg.type_mask,
            msg.coordinate_frame,
            (msg.x, msg.y, msg.z),
            (msg.vx, msg.vy, msg.vz),
            (msg.afx, msg.afy, msg.afz),
            msg.yaw,
            msg.yaw_rate,
        )

    def _count_setpoint(self) -> None:
        self.setpoints += 1

    # --- parameters -------------------------------------------------------------------

    def _param_message(self, name: str, index: int):
        params = self.fw.params
        entry = params.entry(name)
        return self.server.telemetry.param_value(name, entry.value, entry.param_type, len(params), index)

    def _param_request_list(self, link, msg) -> None:
        if not self._for_us(msg):
            return
        for i, name in enumerate(self.fw.params.names()):
            self.server.send(link, self._param_message(name, i))

    def _param_request_read(self, link, msg) -> None:
        if not self._for_us(msg):
            return
        params = self.fw.params
        if msg.param_index >= 0:
            entry = params.by_index(msg.param_index)
            if entry is None:
                return
            name = entry.name
        else:
            name = _param_name(msg.param_id)
            if name not in params:
                return  # ArduPilot does not answer an unknown name (observed)
        self.server.send(
            link, self._param_message(name, msg.param_index if msg.param_index >= 0 else PARAM_INDEX_AFTER_SET)
        )

    def _param_set(self, link, msg) -> None:
        if not self._for_us(msg):
            return
        name = _param_name(msg.param_id)
        if self.fw.params.set(name, msg.param_value) is None:
            return
        reply = self._param_message(name, PARAM_INDEX_AFTER_SET)
        self.server.broadcast(reply)

    # --- streams, time, signing -------------------------------------------------------

    def _request_data_stream(self, link, msg) -> None:
        if self._for_us(msg):
            self.server.request_data_stream(link, msg.req_stream_id, float(msg.req_message_rate), bool(msg.start_stop))

    def _timesync(self, link, msg) -> None:
        if msg.tc1 == 0:
            self.server.send(link, self.server.telemetry.timesync_reply(msg.ts1))

    def _setup_signing(self, link, msg) -> None:
        if not self._for_us(msg, component=False):
            return
        if self.fw.armed:
            logger.info("SETUP_SIGNING ignored while armed")
            return
        key = bytes(msg.secret_key)
        if not any(key) and msg.initial_timestamp == 0:
            self.server.set_signing_key(None)
        else:
            self.server.set_signing_key(key, msg.initial_timestamp)

    def _file_transfer_protocol(self, link, msg) -> None:
        if self._for_us(msg):
            self.ftp.handle(link, msg)


def _param_name(param_id) -> str:
    if isinstance(param_id, bytes):
        param_id = param_id.decode("ascii", "replace")
    return param_id.split("\x00", 1)[0].strip()
