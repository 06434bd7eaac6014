"""Loop latency of the companion: telemetry received -> setpoint sent (docs/method.md#latency).

:func:`measure_loop_latency` runs the real loop (:class:`VehicleLink` pump, decoder,
:class:`Supervisor` in TRACKING with its estimators, alarm, CSV and .tlog logging, the
controller, the setpoint encoder) against a plain-pymavlink peer on loopback UDP that
streams ATTITUDE + LOCAL_POSITION_NED as a hovering GUIDED vehicle, and reports two
figures, median and p99 in microseconds:

- ``internal``: from pymavlink parsing the LOCAL_POSITION_NED (its ``_timestamp``) to
  the SET_ATTITUDE_TARGET having been written to the socket, inside the companion;
- ``round_trip``: at the peer, from sending the LOCAL_POSITION_NED to receiving the
  setpoint that answers it (matched by time_boot_ms, which the companion echoes): the
  internal figure plus two loopback hops.

The issue's target is p99 < 2 ms on the development machine.
"""

from __future__ import annotations

import math
import socket
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from stwind_companion.copter_modes import CopterMode
from stwind_companion.mavlink.link import mavutil


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _HoverPeer(threading.Thread):
    """A GUIDED, armed vehicle hovering 2 m up, streaming at ``rate_hz`` (vehicle time = schedule)."""

    def __init__(self, port: int, rate_hz: float, samples: int):
        super().__init__(daemon=True, name="latency-peer")
        self.conn = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{port}", source_system=1, source_component=1, dialect="ardupilotmega"
        )
        self.period = 1.0 / rate_hz
        self.samples = samples
        self.sent: dict[int, float] = {}
        self.answered: dict[int, float] = {}
        self.finished = threading.Event()

    def run(self) -> None:
        conn = self.conn
        t0 = time.perf_counter()
        next_hb = next_tel = t0
        k = 0
        while k < self.samples:
            now = time.perf_counter()
            if now >= next_hb:
                next_hb = now + 0.5
                conn.mav.heartbeat_send(2, 3, 1 | 16 | 64 | 128, CopterMode.GUIDED, 4)
                conn.mav.ekf_status_report_send(831, 0.1, 0.1, 0.1, 0.1, 0.0)
            if now >= next_tel:
                next_tel += self.period
                ms = 1000 + int(round(k * self.period * 1000.0))  # the nominal schedule: unique per sample
                x = 0.01 * np.sin(0.5 * k * self.period)
                conn.mav.attitude_send(ms, 0.001, -0.002, 0.0, 0.0, 0.0, 0.0)
                self.sent[ms] = time.perf_counter()
                conn.mav.local_position_ned_send(ms, x, 0.0, -2.0, 0.0, 0.0, 0.0)
                k += 1
            while (msg := conn.recv_msg()) is not None:
                if msg.get_type() == "SET_ATTITUDE_TARGET":
                    self.answered.setdefault(int(msg.time_boot_ms), time.perf_counter())
                elif msg.get_type() == "TIMESYNC" and msg.tc1 == 0:  # as ArduPilot: our time in ns
                    conn.mav.timesync_send(int((1000 + k * self.period * 1000.0) * 1e6), msg.ts1)
            conn.select(max(0.0, min(next_tel, next_hb) - time.perf_counter()))
        end = time.perf_counter() + 0.2
        while time.perf_counter() < end:
            while (msg := conn.recv_msg()) is not None:
                if msg.get_type() == "SET_ATTITUDE_TARGET":
                    self.answered.setdefault(int(msg.time_boot_ms), time.perf_counter())
            conn.select(0.01)
        self.finished.set()


def _stats_us(values_s: list[float]) -> dict:
    a = np.asarray(values_s) * 1e6
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99)), "n": int(a.size)}


def measure_loop_latency(
    config=None, samples: int = 2000, rate_hz: float = 200.0, controller: str | None = None, warmup: int = 50
) -> dict:
    """Median and p99 (us) of the companion's loop latency over loopback; see the module."""
    from stwind_companion.alarm import ANGLE_MAX_UNREAD_DEG
    from stwind_companion.app.flightlog import FlightLog
    from stwind_companion.app.mission import load_mission
    from stwind_companion.app.runner import DEFAULT_HOVER_THROTTLE
    from stwind_companion.app.supervisor import Supervisor
    from stwind_companion.config import load_config, replace_in
    from stwind_companion.control import make_controller
    from stwind_companion.mavlink import VehicleLink

    config = replace_in(config if config is not None else load_config(), "supervisor.engage", "on_guided")
    port = _free_udp_port()
    internal: list[float] = []
    with tempfile.TemporaryDirectory(prefix="stwind-latency-") as tmp:
        flight_log = FlightLog(Path(tmp))
        vehicle = VehicleLink.open(config, f"udpin:127.0.0.1:{port}", tlog_path=flight_log.tlog_path)
        try:
            # The peer stands for an autopilot with ArduCopter's defaults (ANGLE_MAX 30 deg, MOT_THST_HOVER).
            sup = Supervisor(
                config,
                vehicle,
                make_controller(controller or config.controller.name, config),
                load_mission(config, "hover"),
                hover_throttle=DEFAULT_HOVER_THROTTLE,
                autopilot_angle_max_rad=math.radians(ANGLE_MAX_UNREAD_DEG),
                flight_log=flight_log,
            )
            last_position: dict = {}
            vehicle.message_hooks.append(
                lambda m: last_position.__setitem__("t", m._timestamp) if m.get_type() == "LOCAL_POSITION_NED" else None
            )
            send = vehicle.send_setpoint

            def timed_send(setpoint, time_boot_ms):
                send(setpoint, time_boot_ms)
                internal.append(time.time() - last_position["t"])

            vehicle.send_setpoint = timed_send
            peer = _HoverPeer(port, rate_hz, samples)
            sup.start()
            peer.start()
            while not peer.finished.is_set():
                sup.step(vehicle.pump(0.05))
            peer.join(1.0)
        finally:
            vehicle.close()
            flight_log.close()
    round_trip = [peer.answered[ms] - t for ms, t in peer.sent.items() if ms in peer.answered]
    return {
        "rate_hz": rate_hz,
        "samples_sent": len(peer.sent),
        "answered": len(round_trip),
        "controller": controller or config.controller.name,
        "internal": _stats_us(internal[warmup:]),
        "round_trip": _stats_us(round_trip[warmup:]),
    }
