"""The MAVLink connection of the companion: open, heartbeat, signing, .tlog.

Thin on purpose: it knows how to talk MAVLink 2 to one autopilot, not what to say.
One :class:`MavlinkLink` wraps a pymavlink connection opened from a URL
(``udpin:0.0.0.0:14550``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT``,
``serial:/dev/ttyAMA0:921600``, ``/dev/serial0,921600``), sends the companion's own
HEARTBEAT at ``heartbeat_rate_hz`` (type ONBOARD_CONTROLLER 18, autopilot INVALID 8,
component 191: docs/arducopter.md#the-companions-identity), optionally signs what it sends with a key read from
a file (docs/arducopter.md#signing), and writes every message both ways to a ``.tlog``
(8-byte big-endian microsecond timestamp + raw packet, the format pymavlink's tools and
MAVExplorer read).

Time: every deadline here uses a :class:`VehicleClock`, wall time multiplied by the
expected speed of the vehicle's clock (1 on a drone, N against a simulator at speed-up
N), so timeouts written in vehicle seconds hold at any simulator speed.
"""

from __future__ import annotations

import logging
import os
import stat
import struct
import time
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

# MAVLink 2 for every connection of this process (signing needs it); pymavlink picks its
# wire protocol from this variable when it loads a dialect.
os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

log = logging.getLogger(__name__)

DIALECT = "ardupilotmega"
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
STATUSTEXT_MAX_CHARS = 50


class LinkError(RuntimeError):
    """The link cannot be opened or used; the message says what to check."""


class VehicleClock:
    """Monotonic wall time scaled to the vehicle's clock (s).

    ``time_scale`` is how many vehicle seconds pass per wall second: 1 for a real
    vehicle, the speed-up factor of a simulator.
    """

    def __init__(self, time_scale: float = 1.0):
        if not (time_scale > 0.0 and time_scale < 1e6):
            raise ValueError(f"time scale must be > 0, got {time_scale}")
        self.time_scale = float(time_scale)

    def now(self) -> float:
        return time.monotonic() * self.time_scale

    def wall_seconds(self, vehicle_seconds: float) -> float:
        return vehicle_seconds / self.time_scale


@dataclass(frozen=True)
class Endpoint:
    """A parsed connection URL: what pymavlink opens, and the baud for serial."""

    device: str
    baud: int
    is_serial: bool


_NETWORK_PREFIXES = ("udpin:", "udpout:", "udp:", "tcp:", "tcpin:")


def parse_url(url: str, default_baud: int) -> Endpoint:
    """Parse a pymavlink URL; only link forms, never a log file path.

    ``serial:/dev/ttyAMA0:921600`` and ``/dev/serial0,921600`` name a serial port and
    baud; ``serial:/dev/ttyUSB0`` and ``/dev/ttyUSB0`` use ``default_baud``.
    """
    url = url.strip()
    if url.startswith(_NETWORK_PREFIXES):
        host_port = url.split(":", 1)[1]
        host, _, port = host_port.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise LinkError(f"bad connection URL {url!r}: expected e.g. udpin:0.0.0.0:14550 or tcp:127.0.0.1:5760")
        return Endpoint(url, default_baud, False)
    if url.startswith("serial:"):
        rest = url[len("serial:") :]
        device, sep, baud = rest.rpartition(":")
        if not sep or not baud.isdigit():
            device, baud = rest, str(default_baud)
        return _serial(device, baud, url)
    if url.startswith("/dev/"):
        device, sep, baud = url.partition(",")
        return _serial(device, baud if sep else str(default_baud), url)
    raise LinkError(
        f"bad connection URL {url!r}: use udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
        "serial:/dev/ttyAMA0:921600 or /dev/serial0,921600"
    )


def _serial(device: str, baud: str, url: str) -> Endpoint:
    if not device.startswith("/dev/") or not baud.isdigit() or int(baud) <= 0:
        raise LinkError(f"bad serial URL {url!r}: expected serial:/dev/ttyAMA0:921600 or /dev/serial0,921600")
    return Endpoint(device, int(baud), True)


def load_signing_key(path: str | Path) -> bytes:
    """The 32-byte MAVLink 2 signing secret from a file: raw bytes or 64 hex digits.

    Refuses a key file that other users can read (the key authorises flight commands).
    """
    p = Path(path)
    try:
        mode = p.stat().st_mode
        data = p.read_bytes()
    except OSError as exc:
        raise LinkError(f"signing key {p}: cannot read: {exc.strerror or exc}") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise LinkError(f"signing key {p}: readable by other users (mode {stat.S_IMODE(mode):o}); fix: chmod 600 {p}")
    text = data.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    if len(data) == 32:
        return data
    raise LinkError(f"signing key {p}: expected 32 raw bytes or 64 hex digits, got {len(data)} bytes")


class TlogWriter:
    """Raw MAVLink log: per message, a big-endian uint64 wall time in us, then the packet."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file: BinaryIO | None = open(self.path, "wb")

    def write(self, msg) -> None:
        if self._file is None:
            return
        usec = int(time.time() * 1e6) & ~3
        self._file.write(struct.pack(">Q", usec) + bytes(msg.get_msgbuf()))

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


class MavlinkLink:
    """One MAVLink 2 connection to an autopilot, with the companion's heartbeat.

    ``receive`` returns the next message from the target system and component (others
    are counted and dropped: a ground station's or a gimbal's traffic is not the
    autopilot's telemetry), sending the heartbeat when due. ``mav`` is pymavlink's encoder for the ``*_send`` calls.
    """

    def __init__(
        self,
        url: str,
        *,
        source_system: int,
        source_component: int,
        target_system: int,
        target_component: int,
        baud: int = 921600,
        heartbeat_rate_hz: float = 1.0,
        signing_key: bytes | None = None,
        tlog_path: str | Path | None = None,
        clock: VehicleClock | None = None,
    ):
        self.endpoint = parse_url(url, baud)
        self.url = url
        self.source_system = source_system
        self.source_component = source_component
        self.target_system = target_system
        self.target_component = target_component
        self.clock = clock or VehicleClock()
        self.heartbeat_period_s = 1.0 / heartbeat_rate_hz
        self.counters = {"received": 0, "sent": 0, "bad_data": 0, "other_system": 0, "other_component": 0}
        self.peer_signs = False  # the autopilot's newest message carried a signature
        self.other_systems: set[int] = set()
        self._next_heartbeat = 0.0
        self._tlog = TlogWriter(tlog_path) if tlog_path else None
        try:
            self.conn = mavutil.mavlink_connection(
                self.endpoint.device,
                baud=self.endpoint.baud,
                source_system=source_system,
                source_component=source_component,
                dialect=DIALECT,
                autoreconnect=self.endpoint.is_serial,
            )
        except (OSError, ValueError) as exc:
            if self._tlog:
                self._tlog.close()
            raise LinkError(f"cannot open {url}: {exc}") from None
        if self.conn.WIRE_PROTOCOL_VERSION != "2.0":  # a v1 dialect was loaded before us
            raise LinkError("pymavlink loaded MAVLink 1; import stwind_companion.mavlink before pymavlink.mavutil")
        self.mav = self.conn.mav
        self.mav.set_send_callback(self._on_send)
        self.signed = signing_key is not None
        if signing_key is not None:
            # Reject unsigned input: ArduPilot signs everything once signing is on.
            self.conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=None)
        log.info(
            "opened %s (MAVLink 2%s), sysid %d compid %d -> target %d/%d",
            url,
            ", signed" if self.signed else "",
            source_system,
            source_component,
            target_system,
            target_component,
        )

    # --- sending ---------------------------------------------------------------------

    def _on_send(self, msg) -> None:
        self.counters["sent"] += 1
        if self._tlog:
            self._tlog.write(msg)

    def send_heartbeat(self) -> None:
        self.mav.heartbeat_send(MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE)

    def heartbeat_if_due(self) -> None:
        now = self.clock.now()
        if now >= self._next_heartbeat:
            self._next_heartbeat = now + self.heartbeat_period_s
            self.send_heartbeat()

    def send_statustext(self, severity: int, text: str) -> None:
        """STATUSTEXT, split in MAVLink 2 chunks of 50 characters when longer."""
        data = text.encode("ascii", errors="replace")
        if len(data) <= STATUSTEXT_MAX_CHARS:
            self.mav.statustext_send(severity, data)
            return
        msg_id = (int(self.clock.now() * 1000) % 65535) + 1  # non-zero id marks a chunked text
        for seq, start in enumerate(range(0, len(data), STATUSTEXT_MAX_CHARS)):
            self.mav.statustext_send(severity, data[start : start + STATUSTEXT_MAX_CHARS], msg_id, seq)

    def send_named_float(self, time_boot_ms: int, name: str, value: float) -> None:
        self.mav.named_value_float_send(int(time_boot_ms) & 0xFFFFFFFF, name.encode("ascii")[:10], float(value))

    def command_long(self, command: int, params: tuple[float, ...], confirmation: int = 0) -> None:
        p = tuple(params) + (0.0,) * (7 - len(params))
        self.mav.command_long_send(self.target_system, self.target_component, command, confirmation, *p)

    # --- receiving -------------------------------------------------------------------

    def receive(self, timeout_s: float):
        """Next message from the target system, or None after ``timeout_s`` vehicle seconds."""
        deadline = self.clock.now() + max(0.0, timeout_s)
        while True:
            self.heartbeat_if_due()
            try:
                msg = self.conn.recv_msg()
            except (OSError, ValueError) as exc:
                raise LinkError(f"{self.url}: receive failed: {exc}") from None
            if msg is not None:
                if msg.get_type() == "BAD_DATA":
                    self.counters["bad_data"] += 1
                    continue
                if msg.get_srcSystem() != self.target_system:
                    self.counters["other_system"] += 1
                    self.other_systems.add(msg.get_srcSystem())
                    continue
                if msg.get_srcComponent() != self.target_component:
                    # A gimbal's or another companion's traffic routed through the
                    # autopilot: its HEARTBEAT is not the vehicle's mode.
                    self.counters["other_component"] += 1
                    continue
                self.counters["received"] += 1
                buf = msg.get_msgbuf()  # MAVLink 2 incompat_flags bit 0: signed (verified or not)
                self.peer_signs = bool(buf[0] == 0xFD and buf[2] & 1)
                if self._tlog:
                    self._tlog.write(msg)
                if self.counters["received"] == 1:
                    # A udpin link learns where to send from the first packet: announce
                    # ourselves now rather than up to a heartbeat period later.
                    self.send_heartbeat()
                return msg
            now = self.clock.now()
            if now >= deadline:
                return None
            wait = min(deadline, self._next_heartbeat) - now
            self.conn.select(max(0.0, self.clock.wall_seconds(wait)))

    def close(self) -> None:
        try:
            self.conn.close()
        finally:
            if self._tlog:
                self._tlog.close()
