"""The real-firmware tests' ground station and flight-log helpers: the 3 kg frame's wind and
alarm, :class:`Watch` (the test's own view of the autopilot, in vehicle time) and the
figures the fault, latency and watchdog tests take from a companion's ``cycles.csv``."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from pymavlink import mavutil
from real_sitl_harness import CompanionRun

from stwind_companion.config import load_config
from stwind_companion.copter_modes import CopterMode

mavlink = mavutil.mavlink
MODE_GUIDED = CopterMode.GUIDED
MODE_LAND = CopterMode.LAND
WIND_M_S = 5.0
"""From the west (SITL_PARAMS): the vehicle leans ~10 deg to hold against it, so a
levelled vehicle (GUID_TIMEOUT) is told apart from a held one."""
ALARM_3KG = {"alarm": {"warn_force_n": 10.0, "alarm_force_n": 12.5}}
"""The wind alarm for the 3 kg frame, below 75 % of what LAND holds at the stock
ANGLE_MAX (m g tan 30 deg = 17.0 N); the defaults are the 1.05 kg paper vehicle's."""
EARTH_RADIUS_M = 6378100.0
"""``RADIUS_OF_EARTH`` of ArduPilot's ``libraries/AP_Math/definitions.h``."""
KEPT = ("ATTITUDE", "ATTITUDE_TARGET", "HEARTBEAT", "GLOBAL_POSITION_INT")
"""What :class:`Watch` keeps of the autopilot's messages (the rest it only listens to)."""


def real_speedup() -> float:
    from conftest import REAL_SITL_SPEEDUP

    return REAL_SITL_SPEEDUP


def wall_bound_s(vehicle_s: float) -> float:
    """A generous wall-clock bound for ``vehicle_s`` of flight (never a pacing)."""
    return vehicle_s / real_speedup() * 3.0 + 30.0


# --- the test's ground station -----------------------------------------------------------


class Watch:
    """A ground station that keeps what it hears from the autopilot, by vehicle time.

    Times are the newest ``time_boot_ms`` received (the companion's routed STATUSTEXTs
    carry none: they are stamped with the autopilot's clock at arrival).
    """

    def __init__(self, gcs, run: CompanionRun):
        self.gcs = gcs
        self.run = run
        self.heard: list[tuple[float, object]] = []

    @property
    def t(self) -> float:
        return self.gcs.last_time_boot_s

    def stream(self, msg_id: int, hz: float, tries: int = 20) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL until the message flows: before "ArduPilot Ready"
        a request may get no ACK, or an ACK and no stream."""
        name = mavlink.mavlink_map[msg_id].msgname
        for _ in range(tries):
            if self.gcs.set_rate(msg_id, hz) == mavlink.MAV_RESULT_ACCEPTED and self.gcs.recv(name, 2.0) is not None:
                return
        pytest.fail(f"no {name} at {hz:g} Hz")

    def until(self, condition, vehicle_s: float = 200.0, *, after_exit: bool = False):
        """Listen until ``condition(t, msg)``; the message, or None if the companion exited
        first (unless ``after_exit``: the autopilot flies on without it)."""
        deadline = time.monotonic() + wall_bound_s(vehicle_s)
        while time.monotonic() < deadline:
            msg = self.gcs.recv(timeout_s=0.5)
            if msg is None:
                if not after_exit and self.run.process.poll() is not None:
                    return None
                continue
            if msg.get_type() in KEPT and (msg.get_srcSystem(), msg.get_srcComponent()) == (1, 1):
                self.heard.append((self.t, msg))
            if condition(self.t, msg):
                return msg
        pytest.fail(f"condition not met within {vehicle_s:g} s of vehicle time; companion: {self.run.output[-1500:]}")

    def until_time(self, t_s: float) -> None:
        assert self.until(lambda t, m: t >= t_s) is not None, self.run.output[-2000:]

    def text(self, needle: str, vehicle_s: float = 200.0) -> float:
        """Vehicle time a STATUSTEXT containing ``needle`` arrived."""
        msg = self.until(lambda t, m: m.get_type() == "STATUSTEXT" and needle in m.text, vehicle_s)
        assert msg is not None, f"no {needle!r}: {self.run.output[-2000:]}"
        return self.t

    def series(self, msg_type: str, t0: float = -math.inf, t1: float = math.inf) -> list:
        return [m for t, m in self.heard if m.get_type() == msg_type and t0 <= t < t1]


def tilt_deg(roll, pitch):
    """Tilt of the thrust axis from vertical: acos(cos roll cos pitch)."""
    return np.degrees(np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0)))


def q_tilt_deg(q) -> float:
    """Tilt of a MAVLink quaternion (w, x, y, z): the body z axis against the vertical."""
    _, x, y, _ = q
    return math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y)))))


def wrap_deg(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


# --- what every flight must show ---------------------------------------------------------


def assert_setpoints_within_limits(c: dict, config_path) -> int:
    """Every setpoint the companion sent is finite and inside its config's limits; the count."""
    limits = load_config(config_path).limits
    sent = c["commanding"] == 1
    names = ("cmd_roll_rad", "cmd_pitch_rad", "cmd_yaw_rad", "cmd_thrust_n", "cmd_thrust_normalized")
    cmd = {k: c[k][sent] for k in names}
    for name, values in cmd.items():
        assert np.isfinite(values).all(), f"{name} not finite at t={c['time_s'][sent][~np.isfinite(values)][:5]}"
    tilt = tilt_deg(cmd["cmd_roll_rad"], cmd["cmd_pitch_rad"])
    assert tilt.max() <= limits.angle_max_deg + 1e-6, tilt.max()
    assert cmd["cmd_thrust_n"].min() >= limits.thrust_min_n - 1e-9, cmd["cmd_thrust_n"].min()
    assert cmd["cmd_thrust_n"].max() <= limits.thrust_max_n + 1e-9, cmd["cmd_thrust_n"].max()
    assert cmd["cmd_thrust_normalized"].min() >= 0.0 and cmd["cmd_thrust_normalized"].max() <= 1.0
    return int(sent.sum())


def xy_error(c: dict) -> np.ndarray:
    return np.hypot(c["x_m"] - c["ref_x_m"], c["y_m"] - c["ref_y_m"])


def window(c: dict, t0: float, t1: float, state: str = "TRACKING") -> np.ndarray:
    return (c["time_s"] >= t0) & (c["time_s"] < t1) & (c["state"] == state)


def state_changes(run: CompanionRun) -> list[tuple[float, str]]:
    return [(float(e["time_s"]), e["text"]) for e in run.events() if e["kind"] == "state" and e["time_s"]]


def set_param_confirmed(gcs, name: str, value: float) -> None:
    """PARAM_SET, confirmed by a PARAM_VALUE carrying the new value (setting one element
    of a Vector3 parameter answers with all three, the others' old values first)."""
    gcs.mav.param_set_send(1, 1, name.encode(), float(value), mavlink.MAV_PARAM_TYPE_REAL32)
    reply = gcs.recv(
        "PARAM_VALUE",
        5.0,
        lambda m: m.param_id == name and math.isclose(m.param_value, value, rel_tol=1e-6, abs_tol=1e-12),
    )  # float32 on the wire
    assert reply is not None, f"{name} not set to {value!r}"
