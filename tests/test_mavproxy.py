"""A real ground station, MAVProxy (``mavproxy`` marker), beside the fake autopilot and the real firmware.

The session a pilot has on the field: ``param show`` (over MAVFTP, tests/test_mavftp.py),
``status``, ``mode guided``, ``arm throttle``, ``takeoff 2``, ``mode land``, disarm after
touchdown, against the fake and against the real firmware. Times are vehicle times
(``time_boot_ms`` / the fake's clock), never wall-clock pacing.
"""

from __future__ import annotations

import sys
import time

import pytest
from pacing import paced
from sitl_client import Client, fast_config, mavlink

from sitl.server import FakeAutopilot

# --- MAVProxy ----------------------------------------------------------------------------

MAVPROXY_SPEEDUP = paced(5.0)
"""Vehicle seconds per wall second for both vehicles (MAVProxy's own timers are wall time)."""
MAVPROXY_WALL_FLOOR_S = 20.0
"""No wait for MAVProxy's output gives up before this much wall time: MAVProxy runs on the
wall clock (it asks for its streams again only every 15 s of wall time, mavproxy.py
``set_stream_rates``), and on a loaded host a few vehicle seconds at a speed-up are too
little wall time for it. A bound on the failure, never a pace: the figures are vehicle time."""
PARAMS_WITHIN_S = 10.0
"""``param show`` answers this soon (vehicle time) after MAVProxy sees the vehicle. Without
a MAVFTP answer MAVProxy falls back to PARAM_REQUEST_LIST only after its FTP timeout: 60 s
of vehicle time at this speed-up (measured against the fake without its MAVFTP server)."""
GUID_OPTIONS = 8
MAVPROXY_STREAMRATE = max(1, int(4 // MAVPROXY_SPEEDUP))
"""MAVProxy's ``set streamrate`` (Hz of vehicle time; 4 is its default). On the field its
streams come at 4 Hz of wall time; at a speed-up the same rate is that many times more
messages per wall second, each parsed and handed to every module in Python (mavproxy.py
``process_master``): at 5x MAVProxy took 28 % of a core at 4 Hz against the fake, 41 %
against the real firmware; 11 % and 18 % at 1 Hz. Under two CPU hogs it kept up even at
4 Hz (its socket's receive queue stayed under 1 KB), but stopped for 90 % of every 200 ms
(SIGSTOP) at 5x it fell further behind every second (the queue growing, ``status`` 4
vehicle s old) where at 1 Hz it kept up. Divided by the speed-up, it asks for no more
messages per wall second than on the field."""
STATUS_FRESH_S = 3.0
"""The GLOBAL_POSITION_INT ``status`` shows is at most this old (vehicle time) when read."""
STATUS_WITHIN_S = 10.0
"""``status`` shows a fresh position this soon (vehicle time) after the vehicle has one."""


def _spawn_mavproxy(url: str, cwd):
    """``mavproxy.py --master URL`` on a pseudo-terminal (its shell reads commands there).

    ``--streamrate -1``: no stream request at start; :meth:`MavProxySession.start_streams`
    asks for them once MAVProxy has seen the vehicle. MAVProxy's own first request is a race:
    main_loop waits only 0.1 s (``wait_heartbeat(timeout=0.1)``) for a heartbeat; without one
    ``set_stream_rates`` finds no vehicle to ask, counts the rate as sent, and asks next
    only when its 15 s wall-clock ``msg_period`` fires (mavproxy.py). Measured against the
    fake: 4 starts in 10 missed it at 5x, 6 in 6 at 1x (the real firmware: 0 in 10); the
    fake then sent nothing but heartbeats (status: ``MasterIn:[13]``, no position)."""
    try:
        import MAVProxy  # noqa: F401
        import pexpect
    except ImportError as exc:
        pytest.skip(f"MAVProxy / pexpect not installed ({exc}); pip install -e '.[test]'")
    log = open(cwd / "mavproxy.log", "w")
    argv = ["-m", "MAVProxy.mavproxy", "--master", url, "--nodtr", "--no-state", "--target-system", "1"]
    argv += ["--streamrate", "-1"]
    return pexpect.spawn(sys.executable, argv, cwd=str(cwd), encoding="utf-8", codec_errors="replace", logfile=log), log


class Observer:
    """The vehicle clock and height, from 10 Hz GLOBAL_POSITION_INT on a second link."""

    def __init__(self, url):
        self.client = Client(url)
        assert self.client.recv("HEARTBEAT", 30.0) is not None
        assert self.client.set_rate(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10.0) == mavlink.MAV_RESULT_ACCEPTED
        self.last = self.client.recv("GLOBAL_POSITION_INT", 5.0)
        assert self.last is not None

    def update(self):
        while (msg := self.client.conn.recv_match(type="GLOBAL_POSITION_INT", blocking=False)) is not None:
            self.last = msg
        return self.last

    @property
    def now_s(self) -> float:
        return self.update().time_boot_ms / 1000.0

    def wait(self, condition, timeout_s: float, idle=None) -> bool:
        """Until ``condition(GLOBAL_POSITION_INT)`` (``timeout_s`` vehicle time); ``idle`` runs
        between samples (reads MAVProxy's output so it never blocks on a full terminal)."""
        start = self.now_s
        while self.now_s - start < timeout_s:
            msg = self.client.recv("GLOBAL_POSITION_INT", 2.0)
            if msg is None:
                return False
            self.last = msg
            if condition(msg):
                return True
            if idle is not None:
                idle()
        return False


class MavProxySession:
    """MAVProxy on the vehicle's first link, driven like a pilot at the keyboard."""

    def __init__(self, url: str, observer: Observer, cwd):
        import pexpect

        self.pexpect = pexpect
        self.proc, self._log = _spawn_mavproxy(url, cwd)
        self.observer = observer
        self.cwd = cwd

    def expect(self, patterns, timeout_s: float = 30.0):
        """(index of the pattern seen, match, vehicle time); fails after ``timeout_s`` vehicle
        time, and never before MAVPROXY_WALL_FLOOR_S of wall time."""
        patterns = [patterns] if isinstance(patterns, str) else list(patterns)
        start = self.observer.now_s
        wall_end = time.monotonic() + MAVPROXY_WALL_FLOOR_S
        while self.observer.now_s - start < timeout_s or time.monotonic() < wall_end:
            try:
                index = self.proc.expect(patterns, timeout=0.05)
            except self.pexpect.TIMEOUT:
                continue
            return index, self.proc.match, self.observer.now_s
        self._log.flush()
        tail = (self.cwd / "mavproxy.log").read_text(errors="replace")[-3000:]
        raise AssertionError(
            f"MAVProxy never printed {patterns!r} in {timeout_s} s of vehicle time; it printed:\n{tail}"
        )

    def command(self, line: str, patterns, timeout_s: float = 10.0):
        self.proc.sendline(line)
        return self.expect(patterns, timeout_s)

    def start_streams(self) -> None:
        """MAVProxy's REQUEST_DATA_STREAM (all streams) to the vehicle it has detected: a new
        ``streamrate`` setting is sent at MAVProxy's next loop (mavproxy.py ``set_stream_rates``)."""
        self.proc.sendline(f"set streamrate {MAVPROXY_STREAMRATE}")

    def skip_output(self) -> None:
        try:
            self.proc.read_nonblocking(65536, timeout=0)
        except (self.pexpect.TIMEOUT, self.pexpect.EOF):
            pass

    def close(self) -> None:
        self.proc.sendline("exit")
        self.proc.terminate(force=True)
        self._log.close()


def mavproxy_session(session: MavProxySession) -> dict:
    """The pilot's session, asserted as ArduCopter behaves; returns its vehicle times."""
    obs = session.observer
    _, _, link_up = session.expect(r"Detected vehicle 1:1")
    session.start_streams()
    session.expect(r"Received \d+ parameters \(ftp\)")  # MAVFTP answered: no fallback
    _, match, shown = session.command("param show GUID_OPTIONS", r"GUID_OPTIONS\s+(\d+(?:\.\d*)?)\s*\r?\n")
    assert float(match.group(1)) == GUID_OPTIONS
    times = {"params_s": shown - link_up}

    # A position (EKF on GPS), and MAVProxy's own streams carry it: ``status`` again, as a
    # pilot would, until it shows a fresh one. The observer's 10 Hz sees the first fix up
    # to one of MAVProxy's stream periods before MAVProxy does (measured: status showed
    # time_boot_ms 9994, lat 0, read at 10.144 s), and a busy MAVProxy may lag a moment.
    assert obs.wait(lambda m: m.lat != 0, 90.0, session.skip_output), "no position"
    times["status_s"], times["stale_status"] = fresh_position(session)

    session.command("mode guided", r"GUIDED>")
    armed_at = None
    deadline = obs.now_s + 60.0
    while armed_at is None and obs.now_s < deadline:
        index, _, t = session.command(
            "arm throttle", [r"(?<!DIS)ARMED", r"COMPONENT_ARM_DISARM: (FAILED|DENIED|TEMPORARILY_REJECTED)"]
        )
        if index == 0:
            armed_at = t
        else:
            obs.wait(lambda m: False, 2.0, session.skip_output)  # pre-arm checks still failing: try again
    assert armed_at is not None, "never armed"
    _, _, takeoff = session.command("takeoff 2", r"NAV_TAKEOFF: ACCEPTED")
    assert obs.wait(lambda m: m.relative_alt >= 1900, 15.0, session.skip_output), "never reached 1.9 m"
    times["climb_s"] = obs.now_s - takeoff
    _, _, land = session.command("mode land", r"LAND>")
    _, _, disarmed = session.expect(r"DISARMED", 30.0)
    times["land_s"] = disarmed - land
    times["height_at_disarm_m"] = obs.update().relative_alt / 1000.0
    return times


def fresh_position(session: MavProxySession) -> tuple[float, int]:
    """``status`` until its GLOBAL_POSITION_INT has a position at most STATUS_FRESH_S old
    when read (and VFR_HUD beside it); the vehicle time that took and the number of stale
    answers before it. Fails after STATUS_WITHIN_S of vehicle time, never before
    MAVPROXY_WALL_FLOOR_S of wall time."""
    obs = session.observer
    start = obs.now_s
    wall_end = time.monotonic() + MAVPROXY_WALL_FLOOR_S
    shown = []
    while True:
        # status lists the messages by name: HEARTBEAT (always there) after GLOBAL_POSITION_INT.
        index, match, read_at = session.command(
            "status",
            [r"GLOBAL_POSITION_INT \{time_boot_ms : (\d+), lat : (-?\d+), lon : (-?\d+)", r"\d+: HEARTBEAT \{"],
        )
        if index == 0:
            time_boot_s, lat = int(match.group(1)) / 1000.0, int(match.group(2))
            session.expect(r"VFR_HUD \{airspeed : \S+, groundspeed : \S+, heading : \d+, throttle : \d+, alt : ")
            if lat != 0 and read_at - time_boot_s < STATUS_FRESH_S:
                return read_at - start, len(shown)
            shown.append((read_at, time_boot_s, lat))
        else:
            shown.append((read_at, None, None))
        assert obs.now_s - start < STATUS_WITHIN_S or time.monotonic() < wall_end, (
            f"status never showed a fresh position (read at, time_boot_s, lat): {shown}"
        )
        obs.wait(lambda m: False, 1.0, session.skip_output)  # the next stream message


def _assert_like_arducopter(times: dict) -> None:
    assert times["params_s"] < PARAMS_WITHIN_S
    assert times["climb_s"] < 8.0  # 1.9 m at WPNAV_SPEED_UP 2.5 m/s after the spool-up
    assert 3.0 < times["land_s"] < 15.0  # 2 m at LAND_SPEED 0.5 m/s, then the land detector
    assert abs(times["height_at_disarm_m"]) < 0.3


@pytest.mark.mavproxy
def test_mavproxy_flies_the_fake(tmp_path):
    config = fast_config(guid_options=GUID_OPTIONS)
    with FakeAutopilot(config, ["tcpin:127.0.0.1:0", "udpin:127.0.0.1:0"], speedup=MAVPROXY_SPEEDUP) as fa:
        observer = Observer(fa.ports[1])
        session = MavProxySession(f"tcp:127.0.0.1:{fa.ports[0]}", observer, tmp_path)
        try:
            times = mavproxy_session(session)
        finally:
            session.close()
        assert fa.error is None
    _assert_like_arducopter(times)


@pytest.mark.mavproxy
@pytest.mark.real_sitl
def test_mavproxy_flies_the_real_firmware(real_sitl, tmp_path):
    sitl = real_sitl({"GUID_OPTIONS": GUID_OPTIONS}, speedup=MAVPROXY_SPEEDUP)
    observer = Observer(sitl.url(0))  # SERIAL0: starts the vehicle clock
    session = MavProxySession(sitl.url(1), observer, tmp_path)
    try:
        times = mavproxy_session(session)
    finally:
        session.close()
    _assert_like_arducopter(times)
