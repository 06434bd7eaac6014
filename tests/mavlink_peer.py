"""A tiny ArduCopter-like MAVLink peer in plain pymavlink, for the companion's link tests.

Not the fake autopilot (sitl): no physics, just enough protocol to check the companion's
MAVLink layer against something it does not share code with: heartbeats, COMMAND_ACKs
(configurable refusals), parameters, message-interval requests, streamed ATTITUDE and
LOCAL_POSITION_NED from a caller-given function of time, and a record of everything the
companion sent. Runs in a thread on loopback UDP.
"""

from __future__ import annotations

import os
import socket
import threading
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def level_hover(t: float):
    """Default telemetry: at rest 2 m up, level."""
    return (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)


class Peer(threading.Thread):
    """Talks to a companion listening on ``udpin:127.0.0.1:PORT``."""

    def __init__(
        self,
        port: int,
        *,
        sysid: int = 1,
        params: dict | None = None,
        heartbeat_hz: float = 20.0,
        deny_intervals: tuple[int, ...] = (),
        ack_commands: bool = True,
        stick_modes: bool = True,
        arm_refusal: str | None = None,
        telemetry=level_hover,
        signing_key: bytes | None = None,
        stream_without_request: bool = False,
        mode: int = 0,
        ignore_commands: tuple[int, ...] = (),
        gimbal_heartbeat: bool = False,
        ack_target: tuple[int, int] = (0, 0),
    ):
        super().__init__(daemon=True)
        self.conn = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{port}", source_system=sysid, source_component=1, dialect="ardupilotmega"
        )
        if signing_key is not None:
            self.conn.setup_signing(signing_key, sign_outgoing=True)
        self.params = dict(
            params if params is not None else {"GUID_OPTIONS": 8.0, "ANGLE_MAX": 4500.0, "MOT_THST_HOVER": 0.39}
        )
        self.heartbeat_period = 1.0 / heartbeat_hz
        self.deny_intervals = set(deny_intervals)
        self.ack_commands = ack_commands
        self.ignore_commands = set(ignore_commands)
        self.gimbal = None
        if gimbal_heartbeat:  # a gimbal on the same system, compid 154, heartbeats with mode 0
            self.gimbal = mavutil.mavlink.MAVLink(self.conn, srcSystem=sysid, srcComponent=154)
        self.ack_target = ack_target
        self.stick_modes = stick_modes
        self.arm_refusal = arm_refusal
        self.telemetry = telemetry
        self.mode = mode
        self.armed = False
        self.intervals: dict[int, float] = {}
        self.data_streams: dict[int, int] = {}
        self.received: list = []
        self.streaming = stream_without_request
        self.stop_event = threading.Event()
        self.t0 = time.monotonic()
        self.lock = threading.Lock()

    # --- helpers for tests ---------------------------------------------------------

    def of_type(self, kind: str) -> list:
        with self.lock:
            return [m for m in self.received if m.get_type() == kind]

    def stop(self) -> None:
        self.stop_event.set()
        self.join(timeout=2.0)
        self.conn.close()

    def time_ms(self) -> int:
        return int((time.monotonic() - self.t0) * 1000)

    # --- the peer ----------------------------------------------------------------------

    def run(self) -> None:
        next_hb = 0.0
        next_tel = 0.0
        while not self.stop_event.is_set():
            now = time.monotonic()
            if now >= next_hb:
                next_hb = now + self.heartbeat_period
                base = 1 | 16 | 64 | (128 if self.armed else 0)
                self.conn.mav.heartbeat_send(2, 3, base, self.mode, 4 if self.armed else 3)
                if self.gimbal is not None:
                    self.gimbal.heartbeat_send(26, 8, 0, 0, 4)
            if now >= next_tel and (self.streaming or 30 in self.intervals or self.data_streams):
                period = 1e-6 * self.intervals.get(32, 20000.0)
                next_tel = now + period
                self._send_telemetry()
            msg = self.conn.recv_msg()
            if msg is None:
                self.conn.select(0.002)
                continue
            if msg.get_type() == "BAD_DATA":
                continue
            with self.lock:
                self.received.append(msg)
            self._handle(msg)

    def _send_telemetry(self) -> None:
        t_ms = self.time_ms()
        pos, vel, att = self.telemetry(t_ms / 1000.0)
        self.conn.mav.attitude_send(t_ms, att[0], att[1], att[2], 0.0, 0.0, 0.0)
        self.conn.mav.local_position_ned_send(t_ms, *pos, *vel)
        self.conn.mav.ekf_status_report_send(831, 0.1, 0.1, 0.1, 0.1, 0.0)

    def _ack(self, command: int, result: int) -> None:
        if self.ack_commands:
            self.conn.mav.command_ack_send(command, result, 0, 0, *self.ack_target)

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "COMMAND_LONG":
            self._command(msg)
        elif kind == "SET_MODE":
            self.mode = int(msg.custom_mode)
        elif kind == "PARAM_REQUEST_READ":
            name = str(msg.param_id)
            if name in self.params:  # real ArduCopter: no reply at all for an unknown name
                self.conn.mav.param_value_send(name.encode(), self.params[name], 6, len(self.params), 0)
        elif kind == "PARAM_SET":
            name = str(msg.param_id)
            if name in self.params:
                self.params[name] = float(msg.param_value)
                self.conn.mav.param_value_send(name.encode(), self.params[name], 6, 65535, 65535)
        elif kind == "REQUEST_DATA_STREAM":
            self.data_streams[int(msg.req_stream_id)] = int(msg.req_message_rate)

    def _command(self, msg) -> None:
        cmd = int(msg.command)
        if cmd in self.ignore_commands:
            return
        if cmd == 176:  # DO_SET_MODE
            if int(msg.param1) & 1 == 0:
                self._ack(cmd, 2)
                return
            self._ack(cmd, 0)
            if self.stick_modes:
                self.mode = int(msg.param2)
        elif cmd == 400:  # ARM_DISARM
            if msg.param1 == 1.0 and self.arm_refusal:
                self.conn.mav.statustext_send(3, self.arm_refusal.encode())
                self._ack(cmd, 4)
                return
            self.armed = msg.param1 == 1.0
            self._ack(cmd, 0)
        elif cmd == 511:  # SET_MESSAGE_INTERVAL
            msg_id = int(msg.param1)
            if msg_id in self.deny_intervals:
                self._ack(cmd, 2)
            else:
                self.intervals[msg_id] = float(msg.param2)
                self._ack(cmd, 0)
        elif cmd == 22:  # NAV_TAKEOFF
            self._ack(cmd, 0 if self.armed else 4)
        else:
            self._ack(cmd, 3)
