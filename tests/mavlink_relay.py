"""A MAVLink TCP relay for the real-firmware tests: a link that can be cut or slowed.

The companion connects to the relay (``tcp:127.0.0.1:PORT``); the relay then connects to
the autopilot (ArduCopter SITL's SERIAL0 or SERIAL1) and forwards whole MAVLink frames
both ways. Connecting upstream only when the companion connects keeps SITL's clock, which
starts on the first SERIAL0 connection, tied to the companion's start.

Faults are in vehicle time, read from the ``time_boot_ms`` of the autopilot's own
telemetry as it passes through (so they mean the same at any simulator speed-up, and the
resolution is the telemetry period, 20 ms at 50 Hz):

- :meth:`MavlinkRelay.pause` drops every frame entering the relay, either way, over a
  window of vehicle time (a radio out of range: nothing is buffered, nothing arrives);
- ``delay_s`` holds every frame for a fixed vehicle time before it goes on (both ways;
  until the first timed telemetry there is no clock, and frames pass at once);
- :meth:`MavlinkRelay.inject` puts a raw frame (e.g. another, unsigned source's
  SET_ATTITUDE_TARGET) into the companion-to-autopilot stream, between two of the
  companion's frames, as if a second sender shared the link.

The relay parses frames only to keep them whole (MAVLink 1 and 2, signed or not); it
never checks or changes their content.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import os
import queue
import select
import socket
import threading
import time
from dataclasses import dataclass, field

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

log = logging.getLogger(__name__)

MAGIC_V1 = 0xFE
MAGIC_V2 = 0xFD
SIGNATURE_LEN = 13
UP = "up"  # companion -> autopilot
DOWN = "down"  # autopilot -> companion


def split_frames(buf: bytearray) -> list[bytes]:
    """Cut the complete frames off the front of ``buf`` (which keeps the incomplete rest).

    Bytes that start no frame are passed on as a chunk of their own: the receiver's
    parser deals with them as it would on a noisy wire.
    """
    out = []
    i = 0
    n = len(buf)
    while i < n:
        magic = buf[i]
        if magic == MAGIC_V2:
            if n - i < 3:
                break
            size = 12 + buf[i + 1] + (SIGNATURE_LEN if buf[i + 2] & mavlink.MAVLINK_IFLAG_SIGNED else 0)
        elif magic == MAGIC_V1:
            if n - i < 2:
                break
            size = 8 + buf[i + 1]
        else:
            j = i
            while j < n and buf[j] not in (MAGIC_V1, MAGIC_V2):
                j += 1
            out.append(bytes(buf[i:j]))
            i = j
            continue
        if n - i < size:
            break
        out.append(bytes(buf[i : i + size]))
        i += size
    del buf[:i]
    return out


def frame_source(frame: bytes) -> tuple[int, int] | None:
    """(sysid, compid) from a frame's header; None for a fragment."""
    if len(frame) >= 10 and frame[0] == MAGIC_V2:
        return frame[5], frame[6]
    if len(frame) >= 8 and frame[0] == MAGIC_V1:
        return frame[3], frame[4]
    return None


@dataclass
class Pause:
    """One link cut: ``duration_s`` of vehicle time from ``start_s`` (None: at once)."""

    duration_s: float
    start_s: float | None = None
    began_s: float | None = None  # vehicle time of the first dropped frame's window
    ended_s: float | None = None  # vehicle time of the first frame let through again
    dropped: collections.Counter = field(default_factory=collections.Counter)  # frames lost, by direction
    done: threading.Event = field(default_factory=threading.Event)

    def wait(self, timeout_s: float) -> bool:
        """Wait (wall, bounded) until the link is back."""
        return self.done.wait(timeout_s)


class MavlinkRelay:
    """Forward one TCP client to ``upstream`` (``(host, port)``), with the faults above.

    ``autopilot`` is the (sysid, compid) whose ``time_boot_ms`` is the vehicle clock
    (routed traffic of other components carries other clocks).
    """

    def __init__(self, upstream: tuple[str, int], *, delay_s: float = 0.0, autopilot: tuple[int, int] = (1, 1)):
        self.upstream = upstream
        self.delay_s = float(delay_s)
        self.autopilot = autopilot
        self.vehicle_time_s: float | None = None
        self.forwarded: collections.Counter = collections.Counter()  # frames delivered, by direction
        self.injected = 0
        self.pauses: list[Pause] = []
        self.connected = threading.Event()
        self._listener = socket.create_server(("127.0.0.1", 0))
        self.port = self._listener.getsockname()[1]
        self._decoder = mavlink.MAVLink(None)
        self._injections: queue.SimpleQueue = queue.SimpleQueue()
        self._delayed = {UP: collections.deque(), DOWN: collections.deque()}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"mavlink-relay-{self.port}", daemon=True)
        self.error: BaseException | None = None

    @property
    def url(self) -> str:
        """Where the companion connects."""
        return f"tcp:127.0.0.1:{self.port}"

    def start(self) -> MavlinkRelay:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5.0)
        self._listener.close()

    def __enter__(self) -> MavlinkRelay:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    # --- faults ------------------------------------------------------------------------

    def pause(self, duration_s: float, start_s: float | None = None) -> Pause:
        """Cut the link for ``duration_s`` vehicle seconds from vehicle time ``start_s``."""
        p = Pause(float(duration_s), start_s)
        self.pauses.append(p)
        return p

    def inject(self, frame: bytes) -> None:
        """Send ``frame`` upstream between two of the client's frames."""
        self._injections.put(bytes(frame))

    def wait_vehicle_time(self, t_s: float, timeout_s: float) -> bool:
        """Wait (wall, bounded) until the relayed telemetry has reached vehicle time ``t_s``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.vehicle_time_s is not None and self.vehicle_time_s >= t_s:
                return True
            if self.error is not None:
                raise RuntimeError(f"relay failed: {self.error!r}")
            time.sleep(0.005)
        return False

    # --- the loop ----------------------------------------------------------------------

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                r, _, _ = select.select([self._listener], [], [], 0.05)
                if r:
                    client, _ = self._listener.accept()
                    self._serve(client)
        except BaseException as exc:  # reported through .error: a test thread must not die silently
            log.exception("relay on port %d failed", self.port)
            self.error = exc

    def _serve(self, client: socket.socket) -> None:
        with contextlib.ExitStack() as stack:
            stack.enter_context(client)
            upstream = stack.enter_context(socket.create_connection(self.upstream, timeout=10.0))
            for s in (client, upstream):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                s.settimeout(10.0)
            self.connected.set()
            log.info("relay %d: client connected, forwarding to %s:%d", self.port, *self.upstream)
            try:
                self._forward(client, upstream)
            except (ConnectionResetError, BrokenPipeError) as exc:  # a side went away mid-write or mid-read
                log.info("relay %d: connection closed (%s)", self.port, exc)

    def _forward(self, client: socket.socket, upstream: socket.socket) -> None:
        buffers = {client: bytearray(), upstream: bytearray()}
        direction = {client: UP, upstream: DOWN}
        out = {UP: upstream, DOWN: client}
        while not self._stop.is_set():
            while not self._injections.empty():
                self.injected += 1
                self._arrive(UP, self._injections.get(), out)
            r, _, _ = select.select([client, upstream], [], [], 0.005)
            for s in r:
                data = s.recv(65536)
                if not data:
                    log.info("relay %d: %s side closed", self.port, direction[s])
                    return
                buf = buffers[s]
                buf.extend(data)
                for frame in split_frames(buf):
                    self._arrive(direction[s], frame, out)
            self._release(out)

    def _arrive(self, way: str, frame: bytes, out: dict) -> None:
        if way == DOWN:
            self._clock(frame)
        now = self.vehicle_time_s
        if self._paused(now, way):
            return
        if self.delay_s > 0.0 and now is not None:
            self._delayed[way].append((now + self.delay_s, frame))
        else:
            self._send(out[way], way, frame)

    def _release(self, out: dict) -> None:
        now = self.vehicle_time_s
        if now is None:
            return
        for way, line in self._delayed.items():
            while line and line[0][0] <= now:
                self._send(out[way], way, line.popleft()[1])

    def _send(self, sock: socket.socket, way: str, frame: bytes) -> None:
        sock.sendall(frame)
        self.forwarded[way] += 1

    def _clock(self, frame: bytes) -> None:
        if frame_source(frame) != self.autopilot:
            return
        try:
            msg = self._decoder.decode(bytearray(frame))
        except mavlink.MAVError:
            return
        t_ms = getattr(msg, "time_boot_ms", None)
        if t_ms is not None:
            t = t_ms / 1000.0
            if self.vehicle_time_s is None or t > self.vehicle_time_s:
                self.vehicle_time_s = t

    def _paused(self, now: float | None, way: str) -> bool:
        for p in self.pauses:
            if p.done.is_set() or now is None:
                continue
            if p.began_s is None:
                if p.start_s is None:
                    p.start_s = now
                if now < p.start_s:
                    continue
                p.began_s = now
                log.info("relay %d: link cut at t=%.3f s for %.2f s", self.port, now, p.duration_s)
            if now >= p.start_s + p.duration_s:
                p.ended_s = now
                p.done.set()
                log.info("relay %d: link back at t=%.3f s (%s dropped)", self.port, now, dict(p.dropped))
                continue
            p.dropped[way] += 1
            return True
        return False
