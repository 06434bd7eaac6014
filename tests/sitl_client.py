"""A plain pymavlink client for the fake autopilot's tests (not the project's MAVLink layer).

Everything here is bounded in wall time and reasons in SIM time (``time_boot_ms``).
"""

from __future__ import annotations

import collections
import os
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from sitl.autopilot.params import PAPER_VEHICLE_AUTOPILOT  # noqa: E402
from sitl.config import load_sitl_config  # noqa: E402

FAST_BOOT = {
    "ready_s": 0.5,
    "ekf_attitude_s": 1.0,
    "gps_detected_s": 1.5,
    "ekf_origin_s": 2.0,
    "arm_ready_s": 2.5,
    "ekf_position_s": 8.0,
}
"""A start-up timeline 10x shorter than ArduCopter's, same order of events."""
FAST_BOOT_EARLY_GPS = {**FAST_BOOT, "ekf_position_s": 4.0}
"""FAST_BOOT with the EKF using GPS at 4 s: the companion's flights that boot on the ground."""
QUICK_BOOT = {
    "ready_s": 0.2,
    "ekf_attitude_s": 0.4,
    "gps_detected_s": 0.6,
    "ekf_origin_s": 0.8,
    "arm_ready_s": 1.0,
    "ekf_position_s": 1.5,
}
"""ArduCopter's boot order, shortened further: the EKF uses GPS at 1.5 s of sim time."""


def fast_config(**autopilot):
    """The simulator's default config with the short boot timeline, the paper vehicle's autopilot
    settings these tests were built on (ANGLE_MAX 45 deg, stale MOT_THST_HOVER 0.54, no
    hover learning: ``PAPER_VEHICLE_AUTOPILOT``) and ``autopilot`` overrides."""
    section = {"boot": dict(FAST_BOOT), **PAPER_VEHICLE_AUTOPILOT}
    section.update(autopilot)
    return load_sitl_config(overrides={"autopilot": section})


class Client:
    """A ground station (sysid 255, compid 190) on ``udpout:127.0.0.1:<port>`` for a port
    number, or on a pymavlink URL (``tcp:127.0.0.1:5762`` for the real SITL's SERIAL1)."""

    def __init__(self, port: int | str, key: bytes | None = None, sysid: int = 255, compid: int = 190):
        url = port if isinstance(port, str) else f"udpout:127.0.0.1:{port}"
        self.conn = mavutil.mavlink_connection(
            url, source_system=sysid, source_component=compid, dialect="ardupilotmega"
        )
        self.conn.mav = mavlink.MAVLink(self.conn, srcSystem=sysid, srcComponent=compid)
        self.conn.mav.robust_parsing = True
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True)
        self.mav = self.conn.mav
        self.texts: list[str] = []
        self.last_time_boot_s = 0.0  # newest time_boot_ms seen: the sim clock as received
        self.received: collections.Counter = collections.Counter()  # messages seen, by type
        self.last: dict = {}  # newest message seen, by type
        self.heartbeat()

    def close(self) -> None:
        self.conn.close()

    def heartbeat(self) -> None:
        self.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE)

    def recv(self, types=None, timeout_s: float = 5.0, condition=None):
        """Next message of ``types`` (all if None) within ``timeout_s`` wall; None if none."""
        deadline = time.monotonic() + timeout_s
        if isinstance(types, str):
            types = [types]
        while time.monotonic() < deadline:
            msg = self.conn.recv_match(blocking=True, timeout=max(0.001, min(0.2, deadline - time.monotonic())))
            if msg is None:
                continue
            self.received[msg.get_type()] += 1
            self.last[msg.get_type()] = msg
            if msg.get_type() == "STATUSTEXT":
                self.texts.append(msg.text)
            self.last_time_boot_s = max(self.last_time_boot_s, getattr(msg, "time_boot_ms", 0) / 1000.0)
            if (types is None or msg.get_type() in types) and (condition is None or condition(msg)):
                return msg
        return None

    def command(self, command: int, *params: float, timeout_s: float = 5.0):
        """COMMAND_LONG to (1, 1); returns the matching COMMAND_ACK.result (None if none)."""
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(1, 1, command, 0, *p)
        ack = self.recv("COMMAND_ACK", timeout_s, lambda m: m.command == command)
        return None if ack is None else ack.result

    def set_mode(self, mode: int, timeout_s: float = 5.0):
        return self.command(
            mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, timeout_s=timeout_s
        )

    def request(self, msg_id: int):
        """MAV_CMD_REQUEST_MESSAGE; the message (it arrives before the ACK) or None."""
        name = mavlink.mavlink_map[msg_id].msgname
        before = self.received[name]
        if self.command(mavlink.MAV_CMD_REQUEST_MESSAGE, msg_id) != mavlink.MAV_RESULT_ACCEPTED:
            return None
        return self.last[name] if self.received[name] > before else self.recv(name, 2.0)

    def set_param(self, name: str, value: float, timeout_s: float = 5.0):
        """PARAM_SET; the value the PARAM_VALUE answer carries (None if none came)."""
        self.mav.param_set_send(1, 1, name.encode(), float(value), mavlink.MAV_PARAM_TYPE_REAL32)
        reply = self.recv("PARAM_VALUE", timeout_s, lambda m: m.param_id == name)
        return None if reply is None else reply.param_value

    def param(self, name: str, timeout_s: float = 5.0):
        """PARAM_REQUEST_READ by name; the value, or None when nothing answers."""
        self.mav.param_request_read_send(1, 1, name.encode(), -1)
        reply = self.recv("PARAM_VALUE", timeout_s, lambda m: m.param_id == name)
        return None if reply is None else reply.param_value

    def set_rate(self, msg_id: int, hz: float):
        return self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz if hz > 0 else -1)

    def wait_heartbeat(self, condition, timeout_s: float = 10.0):
        return self.recv("HEARTBEAT", timeout_s, condition)

    def attitude(self, q, thrust: float, type_mask: int = 7, rates=(0.0, 0.0, 0.0)) -> None:
        self.mav.set_attitude_target_send(0, 1, 1, type_mask, list(q), *rates, thrust)

    def position(self, ref, type_mask: int = 2048) -> None:
        """SET_POSITION_TARGET_LOCAL_NED with position, velocity and acceleration."""
        self.mav.set_position_target_local_ned_send(
            0,
            1,
            1,
            mavlink.MAV_FRAME_LOCAL_NED,
            type_mask,
            *ref.position_ned,
            *ref.velocity_ned,
            *ref.acceleration_ned,
            ref.yaw,
            0.0,
        )


def latest(client: Client, msg_type: str, timeout_s: float = 3.0):
    """The newest ``msg_type`` queued (waits for one): a lock-step client answers that one."""
    msg = client.recv(msg_type, timeout_s)
    while msg is not None:
        newer = client.conn.recv_match(type=msg_type, blocking=False)
        if newer is None:
            break
        msg = newer
    return msg


def fly(client: Client, duration_s: float, setpoint, start_s: float | None = None) -> list:
    """Companion loop: answer each newest LOCAL_POSITION_NED with ``setpoint(t, msg)``.

    ``t`` is sim time since ``start_s`` (default: the first sample). The last sample is
    answered too, so a lock-step simulator never waits between two calls. Returns the
    samples.
    """
    samples = []
    while True:
        msg = latest(client, "LOCAL_POSITION_NED")
        if msg is None:
            raise TimeoutError("no LOCAL_POSITION_NED")
        t_abs = msg.time_boot_ms / 1000.0
        if start_s is None:
            start_s = t_abs
        t = t_abs - start_s
        samples.append((t, msg))
        setpoint(t, msg)
        if t >= duration_s:
            return samples
