"""MAVLink links of the fake autopilot: sockets, signing, fault injection.

A :class:`Link` is one ``--connect`` URL in pymavlink's syntax (``udpin:HOST:PORT``,
``udpout:HOST:PORT``, ``tcpin:HOST:PORT``, ``tcp:HOST:PORT``; port 0 binds a free
port, see :attr:`Link.port`). pymavlink opens the socket; the link reads raw bytes and
parses them itself with a MAVLink 2 ``ardupilotmega`` parser (whatever dialect the
process imported first), so faults can act on bytes:

- ``drop_in_fraction`` / ``drop_out_fraction``: messages lost each way;
- ``corrupt_in_fraction`` / ``corrupt_out_fraction``: one byte flipped in a received
  chunk / a sent message (the peer's CRC check rejects it);
- ``latency_s``: sim-time delay each way;
- a link cut: nothing in or out while the sim time is inside the window.

Received bytes wait in a receive buffer until their time (``latency_s``) and are parsed
then. Like a UART's, the buffer is bounded (``RX_BUFFER_BYTES``): what does not fit
pushes out the oldest bytes, counted in ``LinkStats.overflow_in``, so a flood can delay
and lose input but never grow the queue. Sockets are read ``RX_CHUNK_BYTES`` at a time,
``READ_CHUNKS_PER_POLL`` reads per poll, so megabytes of noise are chewed through in a
fraction of a sim second (ArduCopter answers within one after them) without starving the
simulation loop. Unparseable input (bad CRC, unknown id, junk, bad signature) comes back
from the parser as BAD_DATA and is counted, never raised; the parser resynchronises on
the next frame start. With a signing key (config
``autopilot.signing_key_hex``, SETUP_SIGNING, or the Python API) every message sent is
signed and unsigned or badly signed input is dropped, except RADIO_STATUS / RADIO as
ArduPilot's ``accept_unsigned_callback`` does on a non-USB link (docs/arducopter.md#signing).
"""

from __future__ import annotations

import collections
import logging
import os
import random
import socket
import time
from dataclasses import dataclass, field

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from stwind_companion.typedconfig import ConfigError  # noqa: E402

logger = logging.getLogger(__name__)

READ_CHUNKS_PER_POLL = 64
"""Bound on socket reads per poll, so a flood cannot starve the simulation loop."""
RX_CHUNK_BYTES = 4096
"""Bytes asked of a stream socket per read (pymavlink would ask for a frame's missing
bytes only, a few at a time); a datagram is always read whole."""
RX_BUFFER_BYTES = 65536
"""Receive buffer of a link: 0.7 s of a 921600-baud serial line."""
UNSIGNED_ALLOWED_IDS = (mavlink.MAVLINK_MSG_ID_RADIO_STATUS, mavlink.MAVLINK_MSG_ID_RADIO)
SIGNING_EPOCH_OFFSET_S = 1420070400
"""MAVLink 2 signing timestamps count 10 us units from 2015-01-01 UTC."""


@dataclass
class FaultSettings:
    """Live fault injection (seeded from ``config.autopilot.faults``; settable from tests)."""

    drop_in_fraction: float = 0.0
    drop_out_fraction: float = 0.0
    corrupt_in_fraction: float = 0.0
    corrupt_out_fraction: float = 0.0
    latency_s: float = 0.0
    cut_start_s: float = 0.0
    cut_end_s: float = 0.0

    @classmethod
    def from_config(cls, faults) -> FaultSettings:
        return cls(
            faults.drop_in_fraction,
            faults.drop_out_fraction,
            faults.corrupt_in_fraction,
            faults.corrupt_out_fraction,
            faults.latency_s,
            faults.link_cut_start_s,
            faults.link_cut_start_s + faults.link_cut_duration_s,
        )

    def cut(self, now_s: float) -> bool:
        return self.cut_start_s <= now_s < self.cut_end_s

    def cut_link(self, start_s: float, duration_s: float) -> None:
        self.cut_start_s, self.cut_end_s = start_s, start_s + duration_s


@dataclass
class LinkStats:
    received: int = 0
    sent: int = 0
    bad_data: int = 0
    dropped_in: int = 0
    dropped_out: int = 0
    corrupted_in: int = 0
    corrupted_out: int = 0
    cut_in: int = 0
    cut_out: int = 0
    overflow_in: int = 0
    """Received bytes pushed out of the full receive buffer unparsed."""
    per_type: collections.Counter = field(default_factory=collections.Counter)


class Link:
    """One MAVLink connection of the fake autopilot (see the module docstring)."""

    def __init__(self, url: str, index: int, sysid: int, compid: int, faults: FaultSettings, rng: random.Random):
        self.url = url
        self.index = index
        self.faults = faults
        self._rng = rng
        try:
            self.conn = mavutil.mavlink_connection(
                url, source_system=sysid, source_component=compid, dialect="ardupilotmega"
            )
        except (OSError, ValueError) as exc:
            raise ValueError(f"cannot open link {url!r}: {exc}") from None
        # Our own MAVLink 2 parser/encoder, whatever pymavlink's global dialect is.
        self.mav = mavlink.MAVLink(self.conn, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.conn.mav = self.mav
        self.stats = LinkStats()
        self._out_queue: collections.deque[tuple[float, bytes]] = collections.deque()
        self._in_queue: collections.deque[tuple[float, bytes]] = collections.deque()  # (due sim time, bytes)
        self._in_bytes = 0

    @property
    def port(self) -> int:
        """Local port of the socket (the bound one for udpin/tcpin, useful with port 0)."""
        sock = getattr(self.conn, "listen", None) or self.conn.port
        return sock.getsockname()[1]

    def fileno(self) -> int | None:
        fd = getattr(self.conn, "fd", None)
        return fd if isinstance(fd, int) and fd >= 0 else None

    # --- signing ----------------------------------------------------------------------

    def set_signing_key(self, key: bytes | None, timestamp_10us: int | None = None) -> None:
        """Sign outgoing and require signed input (None: signing off)."""
        signing = self.mav.signing
        if key is None:
            signing.secret_key = None
            signing.sign_outgoing = False
            signing.allow_unsigned_callback = None
            return
        if timestamp_10us is None:
            timestamp_10us = int((time.time() - SIGNING_EPOCH_OFFSET_S) * 1e5)
        signing.secret_key = bytes(key)
        signing.sign_outgoing = True
        signing.link_id = self.index
        signing.timestamp = max(int(timestamp_10us), signing.timestamp)
        signing.allow_unsigned_callback = lambda mav, msg_id: msg_id in UNSIGNED_ALLOWED_IDS

    @property
    def signing_enabled(self) -> bool:
        return self.mav.signing.secret_key is not None

    # --- I/O ----------------------------------------------------------------------------

    def send(self, msg, now_s: float) -> None:
        """Encode (seq, signature) and send, through the faults."""
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        f = self.faults
        if f.cut(now_s):
            self.stats.cut_out += 1
            return
        if f.drop_out_fraction > 0.0 and self._rng.random() < f.drop_out_fraction:
            self.stats.dropped_out += 1
            return
        if f.corrupt_out_fraction > 0.0 and self._rng.random() < f.corrupt_out_fraction:
            buf = self._flip_byte(buf)
            self.stats.corrupted_out += 1
        if f.latency_s > 0.0:
            self._out_queue.append((now_s + f.latency_s, buf))
            return
        self._write(buf)

    def _write(self, buf: bytes) -> None:
        try:
            self.conn.write(buf)
            self.stats.sent += 1
        except OSError as exc:  # a peer that went away must not stop the vehicle
            logger.debug("link %s: write failed: %s", self.url, exc)

    def flush(self, now_s: float) -> None:
        """Send delayed output whose time has come."""
        q = self._out_queue
        while q and q[0][0] <= now_s:
            self._write(q.popleft()[1])

    def poll(self, now_s: float):
        """Yield the messages received and due now (after faults), one chunk at a time.

        A generator, so each message is handled before the next chunk is parsed: a
        SETUP_SIGNING applies to the very next message, as on ArduPilot. BAD_DATA is
        counted, not yielded.
        """
        f = self.faults
        for _ in range(READ_CHUNKS_PER_POLL):
            try:
                data = self.conn.recv(RX_CHUNK_BYTES)
            except OSError as exc:
                logger.debug("link %s: read failed: %s", self.url, exc)
                break
            if not data:
                break
            data = bytes(data)
            if f.cut(now_s):
                self.stats.cut_in += 1
                continue
            if f.corrupt_in_fraction > 0.0 and self._rng.random() < f.corrupt_in_fraction:
                data = self._flip_byte(data)
                self.stats.corrupted_in += 1
            self._buffer_in(now_s + f.latency_s, data)
            yield from self._due(now_s)
        yield from self._due(now_s)

    @property
    def buffered_in_bytes(self) -> int:
        """Bytes received and not parsed yet (at most ``RX_BUFFER_BYTES``)."""
        return self._in_bytes

    def _buffer_in(self, due_s: float, data: bytes) -> None:
        """Into the receive buffer; the oldest bytes make room when it is full (an overrun)."""
        q = self._in_queue
        q.append((due_s, data))
        self._in_bytes += len(data)
        excess = self._in_bytes - RX_BUFFER_BYTES
        while excess > 0:
            oldest_due, oldest = q[0]
            dropped = min(excess, len(oldest))
            if dropped == len(oldest):
                q.popleft()
            else:
                q[0] = (oldest_due, oldest[dropped:])
            self._in_bytes -= dropped
            self.stats.overflow_in += dropped
            excess -= dropped

    def _due(self, now_s: float):
        q = self._in_queue
        f = self.faults
        while q and q[0][0] <= now_s:
            data = q.popleft()[1]
            self._in_bytes -= len(data)
            for msg in self._parse(data):
                if f.drop_in_fraction > 0.0 and self._rng.random() < f.drop_in_fraction:
                    self.stats.dropped_in += 1
                    continue
                yield msg

    def _parse(self, data: bytes) -> list:
        try:
            msgs = self.mav.parse_buffer(data) or []
        except Exception as exc:  # noqa: BLE001 - the parser must never take the vehicle down
            logger.debug("link %s: parser error: %s", self.url, exc)
            self.stats.bad_data += 1
            return []
        good = []
        for msg in msgs:
            # pymavlink cannot check the CRC of an id it does not know and passes the frame
            # on; ArduPilot's parser fails its CRC (no CRC_EXTRA): noise either way.
            if msg.get_type() == "BAD_DATA" or isinstance(msg, mavlink.MAVLink_unknown):
                self.stats.bad_data += 1
            else:
                self.stats.received += 1
                self.stats.per_type[msg.get_type()] += 1
                good.append(msg)
        return good

    def _flip_byte(self, buf: bytes) -> bytes:
        b = bytearray(buf)
        i = self._rng.randrange(len(b))
        b[i] ^= 1 << self._rng.randrange(8)
        return bytes(b)

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass


def free_port(kind: str = "udp", host: str = "127.0.0.1") -> int:
    """A port the OS says is free now (for a subprocess's --connect URL)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM if kind == "udp" else socket.SOCK_STREAM)
    try:
        sock.bind((host, 0))
        return sock.getsockname()[1]
    finally:
        sock.close()


def parse_signing_key(text: str) -> bytes | None:
    """A 64-hex-digit key -> 32 bytes; "" -> None (signing off)."""
    text = text.strip()
    if not text:
        return None
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != 32:
        raise ConfigError("autopilot.signing_key_hex: need 64 hex digits (a 32-byte MAVLink 2 key)")
    return key
