"""The fake ArduCopter over MAVLink: :class:`FakeAutopilot`.

Usage from Python (tests, ``stwind-companion demo``)::

    from sitl.server import FakeAutopilot
    with FakeAutopilot(config, links=["udpin:127.0.0.1:0"], lockstep=True) as fa:
        port = fa.port            # the bound port; connect with udpout:127.0.0.1:<port>
        ...                       # talk MAVLink to it; fa.firmware / fa.plant for truth

or as a process: ``stwind-sitl --connect udpin:127.0.0.1:14551 --lockstep`` (see
:mod:`sitl.cli`), which prints ``stwind-sitl: ready <url> port <n>`` per link once
listening.

One thread runs the loop: read every link (faults applied), handle each message,
advance the firmware one main-loop period (``autopilot.loop_rate_hz``, a whole number
of physics steps), then send what is due (STATUSTEXTs, streamed messages). Same
physics as the in-process simulator (``sitl.plant.SimulatedQuadrotor``).

Time. The simulator's clock is its own: every message carries SIM time
(``time_boot_ms`` = sim ms since boot; TIMESYNC answers in sim ns), so a client that
steps its controller on telemetry timestamps runs unchanged at any speed.

- ``speedup=N`` paces sim time at N x the wall clock (1 = real time); if the CPU cannot
  keep up it runs as fast as it can and does not try to catch up later.
- ``lockstep=True``: each time LOCAL_POSITION_NED goes out, the loop waits until a
  setpoint (SET_ATTITUDE_TARGET or SET_POSITION_TARGET_LOCAL_NED) arrives, or
  ``autopilot.lockstep_timeout_s`` of wall time has passed, before it advances. After a
  timeout nobody is taken to be streaming: it free-runs (capped at ``speedup`` if one
  is given) until the next setpoint arrives, so boot, arming and ground-station use cost
  one timeout, not one per sample. The clock also stays at t = 0 until the first
  setpoint (or one timeout after a client's first message; 2 s if nobody talks), while
  it answers and sends what is due at t = 0. A companion that requests
  LOCAL_POSITION_NED and answers every sample from the first (at t = 0) is flown
  exactly one control period after each, as fast as both can compute, and the run is
  repeatable bit for bit (noise off, or from its seed). Samples pile up in the socket while it free-runs, so a lock-step
  client should answer the NEWEST LOCAL_POSITION_NED it has (drain its socket), as
  the companion does anyway (docs/method.md#latency).
- ``on_step`` (Python only): called in the loop thread after every period with the
  server, to record truth or inject faults at exact sim times; :meth:`call` runs a
  function in the loop thread between periods (thread-safe access to the firmware).
"""

from __future__ import annotations

import logging
import math
import queue
import random
import select
import threading
import time
from collections.abc import Callable, Iterable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot.firmware import Firmware
from sitl.autopilot.params import stream_rate_name
from sitl.autopilot.sim_wind import ParameterWind
from sitl.config import load_sitl_config
from sitl.plant import SimulatedQuadrotor
from sitl.server.handler import PARAM_INDEX_AFTER_SET, MessageHandler
from sitl.server.links import FaultSettings, Link, parse_signing_key
from sitl.server.streams import MAX_STREAM_RATE_HZ, STREAM_GROUPS, STREAM_RATE_GROUP, StreamSchedule
from sitl.server.telemetry import Home, Telemetry
from stwind_companion.typedconfig import ConfigError, replace_in

logger = logging.getLogger(__name__)

LOCKSTEP_START_GRACE_S = 2.0
"""Lock-step waits at t = 0 this long (wall) for a client that sends nothing at all."""
MAX_LAG_S = 0.5
"""In speed-up mode, a backlog larger than this (sim s) is dropped rather than caught up."""
IDLE_S = 0.002


class FakeAutopilot:
    """A simulated ArduCopter vehicle speaking MAVLink 2 on one or more links.

    ``config`` (a :class:`~sitl.config.SitlConfig`, default: :func:`~sitl.config.load_sitl_config`)
    supplies the plant (``vehicle``, ``sim``) and the ``autopilot`` section. ``links`` are pymavlink URLs (port 0 = a free one, see
    :attr:`ports`). ``wind``: a plant wind model (default: a
    :class:`~sitl.autopilot.sim_wind.ParameterWind`, calm, driven by the SIM_WIND_*
    parameters). ``airborne`` starts hovering at ``initial_position_ned`` in GUIDED,
    armed, EKF healthy (the scenarios of docs/method.md#scenarios-and-metrics); otherwise it boots on the ground.
    ``home`` (lat, lon, alt) overrides ``autopilot.home``; ``signing_key`` (32 bytes)
    overrides ``autopilot.signing_key_hex``.
    """

    def __init__(
        self,
        config=None,
        links: Iterable[str] = ("udpin:127.0.0.1:0",),
        *,
        speedup: float | None = None,
        lockstep: bool = False,
        wind=None,
        noise: bool = False,
        seed: int | None = None,
        home: tuple[float, float, float] | None = None,
        airborne: bool = False,
        initial_position_ned=(0.0, 0.0, -2.0),
        initial_yaw: float = 0.0,
        signing_key: bytes | None = None,
        on_step: Callable[[FakeAutopilot], None] | None = None,
    ):
        config = config if config is not None else load_sitl_config()
        if home is not None:
            if len(home) != 3 or not all(math.isfinite(float(c)) for c in home):
                raise ConfigError(f"home must be LAT,LON,ALT (3 finite numbers), got {home!r}")
            config = replace_in(config, "autopilot.home", tuple(float(c) for c in home))
        ap = config.autopilot
        if speedup is not None and not (speedup > 0.0):
            raise ConfigError(f"speed-up must be > 0, got {speedup}")
        self.config = config
        self.lockstep = bool(lockstep)
        self.speedup = speedup if speedup is not None else (math.inf if lockstep else 1.0)
        self.seed = config.sim.seed if seed is None else int(seed)
        self.wind = wind if wind is not None else ParameterWind(config, seed=self.seed)
        self.plant = SimulatedQuadrotor(
            config,
            self.wind,
            noise=noise,
            seed=self.seed,
            initial_position_ned=initial_position_ned,
            initial_yaw=initial_yaw,
            on_ground=not airborne,
        )
        wind_params = self.wind.parameters if isinstance(self.wind, ParameterWind) else (0.0, 180.0, 0.0, 0.0, 90.0)
        links = list(links)
        self.firmware = Firmware(
            config, self.plant, wind_params=wind_params, airborne=airborne, mavlink_channels=len(links)
        )
        if isinstance(self.wind, ParameterWind):
            self.wind.attach(self.firmware.params)
        self.faults = FaultSettings.from_config(ap.faults)
        rng = random.Random(ap.faults.seed)
        self.links: list[Link] = []
        try:
            for i, url in enumerate(links):
                self.links.append(Link(url, i, ap.sysid, ap.component_id, self.faults, rng))
        except ValueError as exc:
            self._close_links()
            raise ConfigError(str(exc)) from None
        if not self.links:
            raise ConfigError("at least one link (--connect URL) is needed")
        self.telemetry = Telemetry(self.firmware, Home(*ap.home), ap.heartbeat_hz)
        self.telemetry.default_intervals_s[mavlink.MAVLINK_MSG_ID_TIMESYNC] = ap.timesync_interval_s
        start = self.firmware.time_boot_s
        self.schedules = [StreamSchedule(self.telemetry.default_intervals_s, start) for _ in self.links]
        self.handler = MessageHandler(self)
        key = signing_key if signing_key is not None else parse_signing_key(ap.signing_key_hex)
        if key is not None:
            self.set_signing_key(key)
        self.on_step = on_step
        self._origin_announced = False
        self._calls: queue.SimpleQueue = queue.SimpleQueue()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.lockstep_waits = 0
        self.lockstep_timeouts = 0
        self.wall_time_s = 0.0
        self.error: BaseException | None = None

    # --- lifecycle ----------------------------------------------------------------------

    @property
    def port(self) -> int:
        """Local port of the first link."""
        return self.links[0].port

    @property
    def ports(self) -> list[int]:
        return [link.port for link in self.links]

    def start(self) -> FakeAutopilot:
        if self._thread is not None:
            raise RuntimeError("already started")
        self._thread = threading.Thread(target=self._run_guarded, name="fake-autopilot", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
        self._close_links()

    def __enter__(self) -> FakeAutopilot:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def wait(self) -> None:
        """Block until stopped (the CLI's main thread)."""
        while self.running:
            self._thread.join(0.2)

    def _close_links(self) -> None:
        for link in self.links:
            link.close()

    # --- thread-safe access -------------------------------------------------------------

    def call(self, fn: Callable[[], object], timeout_s: float = 5.0):
        """Run ``fn()`` in the loop thread between two periods and return its result."""
        if not self.running:
            return fn()
        done = threading.Event()
        box: list = []
        self._calls.put((fn, box, done))
        if not done.wait(timeout_s):
            raise TimeoutError("fake autopilot loop did not run the call")
        if isinstance(box[0], BaseException):
            raise box[0]
        return box[0]

    def wait_sim_time(self, t_s: float, timeout_s: float = 30.0) -> bool:
        """Wait (wall time at most ``timeout_s``) until the sim clock reaches ``t_s``."""
        deadline = time.monotonic() + timeout_s
        while self.firmware.time_boot_s < t_s:
            if time.monotonic() > deadline or not self.running:
                return False
            time.sleep(0.001)
        return True

    def set_signing_key(self, key: bytes | None, timestamp_10us: int | None = None) -> None:
        """MAVLink 2 signing on every link (None: off); as SETUP_SIGNING does."""
        for link in self.links:
            link.set_signing_key(key, timestamp_10us)
        logger.info("signing %s", "enabled" if key is not None else "disabled")

    # --- sending ------------------------------------------------------------------------

    def send(self, link: Link, msg) -> None:
        link.send(msg, self.firmware.time_boot_s)

    def broadcast(self, msg) -> None:
        """To every active link: ArduPilot queues STATUSTEXT and PARAM_VALUE for the
        channels that have received a MAVLink message (``GCS_MAVLINK::active_channel_mask``);
        a link nobody has spoken on yet gets only its streams (HEARTBEAT)."""
        for link in self.links:
            if link.stats.received:
                link.send(msg, self.firmware.time_boot_s)

    def request_data_stream(self, link: Link, stream_id: int, rate_hz: float, start: bool) -> None:
        """REQUEST_DATA_STREAM (GCS_MAVLINK::handle_request_data_stream): the group's
        messages at ``rate_hz`` on ``link`` only (0 or ``start`` false stops them), and the
        link's MAVn_<group> rate parameter set to match, without a PARAM_VALUE (``set``,
        not saved). MAV_DATA_STREAM_ALL sets every group."""
        groups = list(STREAM_GROUPS) if stream_id == mavlink.MAV_DATA_STREAM_ALL else [stream_id]
        rate_hz = min(max(rate_hz, 0.0), MAX_STREAM_RATE_HZ) if start else 0.0
        schedule, now = self.schedules[link.index], self.firmware.time_boot_s
        for group in groups:
            for msg_id in STREAM_GROUPS.get(group, ()):
                schedule.set_interval(msg_id, 1.0 / rate_hz if rate_hz > 0.0 else None, now)
            if group in STREAM_RATE_GROUP:
                self.firmware.params.set(stream_rate_name(link.index, STREAM_RATE_GROUP[group]), rate_hz)

    # --- the loop -----------------------------------------------------------------------

    def _run_guarded(self) -> None:
        try:
            self._run()
        except BaseException as exc:  # noqa: BLE001 - report, then stop the thread cleanly
            self.error = exc
            logger.exception("fake autopilot loop stopped")

    def _run(self) -> None:
        fw = self.firmware
        wall_start = wall0 = time.perf_counter()
        sim0 = fw.time_boot_s
        waiting_since: float | None = None
        awaited = 0
        timed_out_at = -1  # setpoint count at the last timeout: the stream has stopped
        timeout = self.config.autopilot.lockstep_timeout_s
        if self.lockstep and not self._hold_at_start(timeout):
            timed_out_at = 0
        while not self._stop.is_set():
            self._service(fw.time_boot_s)
            if waiting_since is not None:
                if self.handler.setpoints > awaited:
                    waiting_since = None
                elif time.perf_counter() - waiting_since > timeout:
                    waiting_since = None
                    timed_out_at = awaited
                    self.lockstep_timeouts += 1
                else:
                    self._idle(0.0002)
                    continue
            if math.isfinite(self.speedup):
                due = sim0 + (time.perf_counter() - wall0) * self.speedup
                now = fw.time_boot_s
                if now >= due:
                    self._idle(min(IDLE_S, (now - due) / self.speedup + 1e-5))
                    continue
                if due - now > MAX_LAG_S:
                    wall0, sim0 = time.perf_counter(), now
            fw.step()
            if not math.isfinite(self.speedup) and not (self.lockstep and self.handler.setpoints > timed_out_at):
                # Free-running: let other threads (an in-process client) in between periods,
                # or this loop starves them on the GIL (seconds for a connect).
                time.sleep(0)
            position_sent = self._after_step()
            if self.on_step is not None:
                self.on_step(self)
            if self.lockstep and position_sent and self.handler.setpoints > timed_out_at:
                waiting_since = time.perf_counter()
                awaited = self.handler.setpoints
                self.lockstep_waits += 1
            self.wall_time_s = time.perf_counter() - wall_start

    def _hold_at_start(self, timeout: float) -> bool:
        """Lock-step: stay at t = 0 until the first setpoint (True), so a run is repeatable.

        It answers and sends what is due at t = 0 meanwhile (HEARTBEAT, the first sample
        of each stream requested), and gives up (False) ``timeout`` after a client's
        first message, or after ``LOCKSTEP_START_GRACE_S`` if nobody says anything.
        """
        start = time.perf_counter()
        first_message: float | None = None
        while not self._stop.is_set():
            self._service(self.firmware.time_boot_s)
            self._after_step()
            if self.handler.setpoints > 0:
                return True
            now = time.perf_counter()
            if first_message is None and any(link.stats.received for link in self.links):
                first_message = now
            if (first_message is not None and now - first_message > timeout) or now - start > LOCKSTEP_START_GRACE_S:
                return False
            self._idle(0.0005)
        return False

    def _service(self, now: float) -> None:
        for link in self.links:
            for msg in link.poll(now):
                self.handler.handle(link, msg)
            link.flush(now)
        while True:
            try:
                fn, box, done = self._calls.get_nowait()
            except queue.Empty:
                break
            try:
                box.append(fn())
            except Exception as exc:  # noqa: BLE001 - handed back to the caller
                box.append(exc)
            done.set()

    def _idle(self, seconds: float) -> None:
        fds = [fd for fd in (link.fileno() for link in self.links) if fd is not None]
        if fds:
            try:
                select.select(fds, [], [], seconds)
                return
            except (OSError, ValueError):
                pass
        time.sleep(seconds)

    def _after_step(self) -> bool:
        """Send STATUSTEXTs and what is due; True if a LOCAL_POSITION_NED went out."""
        fw, telemetry = self.firmware, self.telemetry
        self.flush_texts()
        now = fw.time_boot_s
        if not self._origin_announced and fw.ekf.origin_set(now):
            # AP_AHRS's origin set: GPS_GLOBAL_ORIGIN and HOME_POSITION once, on every link.
            self._origin_announced = True
            for msg_id in (mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, mavlink.MAVLINK_MSG_ID_HOME_POSITION):
                for msg in telemetry.build(msg_id):
                    for link in self.links:
                        link.send(msg, now)
        built: dict[int, list] = {}
        position_sent = False
        for link, schedule in zip(self.links, self.schedules):
            for msg_id in schedule.due(now):
                if msg_id not in built:
                    built[msg_id] = telemetry.build(msg_id)
                for msg in built[msg_id]:
                    link.send(msg, now)
                    position_sent |= msg_id == mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED
        return position_sent

    def flush_texts(self) -> None:
        """Send the firmware's queued STATUSTEXTs, and a PARAM_VALUE for each parameter it
        saved itself, on every active link now."""
        fw = self.firmware
        while fw.texts:
            severity, text = fw.texts.popleft()
            self.broadcast(self.telemetry.statustext(severity, text))
        while fw.saved_params:
            name = fw.saved_params.popleft()
            entry = fw.params.entry(name)
            self.broadcast(
                self.telemetry.param_value(name, entry.value, entry.param_type, len(fw.params), PARAM_INDEX_AFTER_SET)
            )

    def stats(self) -> dict:
        """Counters for tests and the CLI's exit line."""
        return {
            "sim_time_s": self.firmware.time_boot_s,
            "wall_time_s": self.wall_time_s,
            "bad_data": sum(link.stats.bad_data for link in self.links),
            "received": sum(link.stats.received for link in self.links),
            "sent": sum(link.stats.sent for link in self.links),
            "handler_errors": self.handler.errors,
            "rejected_targets": self.firmware.rejected_targets,
            "lockstep_waits": self.lockstep_waits,
            "lockstep_timeouts": self.lockstep_timeouts,
        }
