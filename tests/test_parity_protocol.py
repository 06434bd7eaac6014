"""The fake autopilot's protocol against the real ArduCopter 4.7 SITL: same tests, both.

Every test runs twice, on the fake (``sitl.server.FakeAutopilot``, ArduCopter's defaults:
no overrides) and on the real firmware (``real_sitl``: skipped where the binary is absent),
and asserts the same numbers on both: what a ground station or a companion sees at boot,
when arming, in flight, of the parameters and of the telemetry streams.

Each autopilot boots once for the module (three links: SERIAL0-2 on the real one); the
tests run in file order on that one vehicle, so they follow its boot: the heartbeat at
boot, arming refused while the EKF has no position, parameters and streams while it
waits for GPS, then arming, flight and landing. Times are vehicle times (SYSTEM_TIME
streamed on link 1, ``time_boot_ms``); wall-clock limits only bound the waits. The real
firmware boots at 2x and goes on at ``PROTOCOL_SPEEDUP`` once the boot's events are seen
(the ``vehicle`` fixture).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import pytest
from pacing import paced
from sitl_client import Client, mavlink

from sitl.ardupilot import ArduCopterSitl
from sitl.config import load_sitl_config
from sitl.server import FakeAutopilot

FAKE_SPEEDUP = paced(10.0)
BOOT_SPEEDUP = paced(2.0)
"""The real firmware's boot: its timeline is asserted event by event, and at 5x a busy
machine let the firmware run past an event before the test looked for it (it waits for
the EKF origin at PROTOCOL_SPEEDUP: nothing is asserted in between)."""
PROTOCOL_SPEEDUP = paced(10.0)
"""The real firmware after its boot's events: what follows is counted and timed in vehicle
time only, and no closed loop runs from the tests (SIM_SPEEDUP, which SIM_Aircraft.cpp
applies from the next frame on)."""
REAL_PARAMS = {"MOT_THST_HOVER": 0.35}
"""ArduCopter's compiled default (AP_MotorsMulticopter.h), which SITL's copter.parm sets
to 0.39 for its 3 kg frame: restored so both report the firmware's default."""
CLOCK_HZ = 10.0
BOOT_BASE_MODE = 89  # 1 | 8 | 16 | 64: AC_PosControl's NE "active" before the first loop
STABILIZE_BASE_MODE = 81  # 1 | 16 | 64
GUIDED_BASE_MODE = 89  # NE controller initialised in GUIDED / LAND, even disarmed
ARMED = 128
STREAMED_UNASKED = {"HEARTBEAT", "STATUSTEXT", "TIMESYNC", "PARAM_VALUE", "GPS_GLOBAL_ORIGIN", "HOME_POSITION"}

# REQUEST_DATA_STREAM groups: what each must send on both (the fake builds these) and
# everything the real firmware sends in it (ArduCopter/GCS_MAVLink_Copter.cpp, measured).
STREAM_GROUPS = {
    mavlink.MAV_DATA_STREAM_RAW_SENSORS: (
        {"RAW_IMU", "SCALED_PRESSURE"},
        {"SCALED_IMU2", "SCALED_IMU3", "SCALED_PRESSURE2"},
    ),
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: (
        {"SYS_STATUS", "POWER_STATUS", "MEMINFO", "MISSION_CURRENT", "GPS_RAW_INT", "NAV_CONTROLLER_OUTPUT"},
        set(),
    ),
    mavlink.MAV_DATA_STREAM_RC_CHANNELS: ({"SERVO_OUTPUT_RAW", "RC_CHANNELS"}, set()),
    mavlink.MAV_DATA_STREAM_RAW_CONTROLLER: (set(), set()),
    mavlink.MAV_DATA_STREAM_POSITION: ({"GLOBAL_POSITION_INT"}, {"LOCAL_POSITION_NED"}),  # no position yet
    mavlink.MAV_DATA_STREAM_EXTRA1: ({"ATTITUDE", "AHRS2"}, {"SIMSTATE", "ESC_TELEMETRY_1_TO_4"}),
    mavlink.MAV_DATA_STREAM_EXTRA2: ({"VFR_HUD"}, set()),
    mavlink.MAV_DATA_STREAM_EXTRA3: (
        {"AHRS", "SYSTEM_TIME", "WIND", "EKF_STATUS_REPORT", "VIBRATION", "BATTERY_STATUS"},
        {"TERRAIN_REQUEST", "TERRAIN_REPORT"},
    ),
}
STREAM_RATE_PARAM = {
    mavlink.MAV_DATA_STREAM_RAW_SENSORS: "RAW_SENS",
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: "EXT_STAT",
    mavlink.MAV_DATA_STREAM_RC_CHANNELS: "RC_CHAN",
    mavlink.MAV_DATA_STREAM_RAW_CONTROLLER: "RAW_CTRL",
    mavlink.MAV_DATA_STREAM_POSITION: "POSITION",
    mavlink.MAV_DATA_STREAM_EXTRA1: "EXTRA1",
    mavlink.MAV_DATA_STREAM_EXTRA2: "EXTRA2",
    mavlink.MAV_DATA_STREAM_EXTRA3: "EXTRA3",
}

# ArduCopter 4.7's defaults as the binary reports them: (value, MAV_PARAM_TYPE).
PARAM_DEFAULTS = {
    "ANGLE_MAX": (3000.0, mavlink.MAV_PARAM_TYPE_INT16),
    "MOT_THST_HOVER": (0.35, mavlink.MAV_PARAM_TYPE_REAL32),
    "MOT_HOVER_LEARN": (2.0, mavlink.MAV_PARAM_TYPE_INT8),
    "MOT_THST_EXPO": (0.65, mavlink.MAV_PARAM_TYPE_REAL32),
    "MOT_SPOOL_TIME": (0.5, mavlink.MAV_PARAM_TYPE_REAL32),
    "MAV_SYSID": (1.0, mavlink.MAV_PARAM_TYPE_INT16),
    "GUID_OPTIONS": (0.0, mavlink.MAV_PARAM_TYPE_INT32),
    "GUID_TIMEOUT": (3.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "ATC_ANGLE_BOOST": (1.0, mavlink.MAV_PARAM_TYPE_INT8),
    "LAND_SPEED": (50.0, mavlink.MAV_PARAM_TYPE_INT16),
    "LAND_SPEED_HIGH": (0.0, mavlink.MAV_PARAM_TYPE_INT16),
    "LAND_ALT_LOW": (1000.0, mavlink.MAV_PARAM_TYPE_INT16),
    "DISARM_DELAY": (10.0, mavlink.MAV_PARAM_TYPE_INT8),
    "WPNAV_SPEED": (1000.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "WPNAV_ACCEL": (250.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "WPNAV_SPEED_UP": (250.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "WPNAV_SPEED_DN": (150.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "WPNAV_ACCEL_Z": (100.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "RTL_ALT": (1500.0, mavlink.MAV_PARAM_TYPE_INT32),
    "ARMING_CHECK": (1.0, mavlink.MAV_PARAM_TYPE_INT32),
    "FS_EKF_THRESH": (0.8, mavlink.MAV_PARAM_TYPE_REAL32),
    "SIM_WIND_SPD": (0.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "SIM_WIND_DIR": (180.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "SIM_WIND_TURB": (0.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "SIM_WIND_T": (0.0, mavlink.MAV_PARAM_TYPE_INT8),
    "SIM_WIND_T_ALT": (60.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "SIM_WIND_T_COEF": (0.01, mavlink.MAV_PARAM_TYPE_REAL32),
    "SIM_WIND_TC": (5.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "SIM_WIND_DIR_Z": (0.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "SIM_GPS1_GLTCH_X": (0.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "SIM_GPS1_GLTCH_Y": (0.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "SIM_GPS1_GLTCH_Z": (0.0, mavlink.MAV_PARAM_TYPE_REAL32),
    "MAV1_POSITION": (0.0, mavlink.MAV_PARAM_TYPE_INT16),
    "MAV2_EXTRA1": (0.0, mavlink.MAV_PARAM_TYPE_INT16),
    "MAV3_EXTRA3": (0.0, mavlink.MAV_PARAM_TYPE_INT16),
}
NOT_IN_4_7 = ("SYSID_THISMAV", "SR0_POSITION", "ATC_ANGLE_MAX")
PARAM_INDEX_BY_NAME = 65535


@dataclass
class Vehicle:
    """One booted autopilot and a ground station on each of its three links."""

    kind: str
    links: list[Client]
    past_boot: bool = False

    @property
    def clock(self) -> Client:
        return self.links[1]

    def pace(self, speedup: float) -> None:
        """The real firmware on at ``speedup`` (the fake keeps FAKE_SPEEDUP)."""
        if self.kind == "real":
            assert self.clock.set_param("SIM_SPEEDUP", speedup) == pytest.approx(speedup)

    def boot_seen(self) -> Vehicle:
        """The boot's events are asserted: the real firmware on at PROTOCOL_SPEEDUP."""
        if not self.past_boot:
            self.pace(PROTOCOL_SPEEDUP)
        self.past_boot = True
        return self

    def now(self) -> float:
        """Vehicle time (s) from the newest SYSTEM_TIME on link 1."""
        self.clock.recv("SYSTEM_TIME", 5.0)
        return self.clock.last_time_boot_s

    def wait_until(self, t_s: float, timeout_s: float = 60.0) -> None:
        assert self.clock.recv("SYSTEM_TIME", timeout_s, lambda m: m.time_boot_ms >= t_s * 1000.0) is not None

    def wait_text(self, text: str, timeout_s: float = 60.0) -> None:
        if not any(text in link.texts for link in self.links):  # it may already have come
            assert self.clock.recv("STATUSTEXT", timeout_s, lambda m: m.text == text) is not None, text

    def collect(self, span_s: float, *observed: Client) -> list[list]:
        """Every message on each of ``observed`` while the vehicle clock advances ``span_s``."""
        for client in observed:
            client.heartbeat()  # a ground station's 1 Hz presence, as a real one keeps it up
            while (msg := client.conn.recv_match(blocking=False)) is not None:  # what came before
                if msg.get_type() == "STATUSTEXT":
                    client.texts.append(msg.text)  # a text drained here must not be missed later
        end = self.now() + span_s
        out: list[list] = [[] for _ in observed]
        deadline = time.monotonic() + 30.0
        while self.clock.last_time_boot_s < end and time.monotonic() < deadline:
            self.clock.recv("SYSTEM_TIME", 0.05)
            for client, messages in zip(observed, out):
                while (m := client.conn.recv_match(blocking=False)) is not None:
                    messages.append(m)
                    if m.get_type() == "STATUSTEXT":
                        client.texts.append(m.text)
        return out


def _text_after(client: Client, before: int, condition, timeout_s: float = 5.0) -> str | None:
    """The first STATUSTEXT since ``client.texts[before]`` that meets ``condition`` (STATUSTEXT
    may follow its COMMAND_ACK: ArduPilot queues texts)."""
    for text in client.texts[before:]:
        if condition(text):
            return text
    msg = client.recv("STATUSTEXT", timeout_s, lambda m: condition(m.text))
    return None if msg is None else msg.text


def _until(client: Client, condition, timeout_s: float) -> list:
    """Every message received until one meets ``condition`` (that one last); [] on timeout."""
    out = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = client.recv(timeout_s=max(0.01, deadline - time.monotonic()))
        if m is not None:
            out.append(m)
            if condition(m):
                return out
    return []


def _clients(urls) -> list[Client]:
    clients = []
    for url in urls:
        deadline = time.monotonic() + 10.0
        while True:
            try:
                clients.append(Client(url))
                break
            except OSError:  # the real SITL opens SERIAL1/2 once SERIAL0 is connected
                assert time.monotonic() < deadline
                time.sleep(0.05)
    return clients


def _start_clock(links: list[Client]) -> list[Client]:
    """SYSTEM_TIME on link 1 once ArduPilot is ready (the first non-BOOT HEARTBEAT there),
    asked again until it flows: before "ArduPilot Ready" the real firmware leaves a
    request unanswered (5 s of wall time for the ACK) or ACKs it and drops it."""
    assert links[1].wait_heartbeat(lambda m: m.system_status != mavlink.MAV_STATE_BOOT, 30.0) is not None
    for _ in range(5):
        links[1].set_rate(mavlink.MAVLINK_MSG_ID_SYSTEM_TIME, CLOCK_HZ)
        if links[1].recv("SYSTEM_TIME", 2.0) is not None:
            return links
    raise AssertionError("no SYSTEM_TIME on link 1")


@pytest.fixture(scope="module", params=["fake", pytest.param("real", marks=pytest.mark.real_sitl)])
def booting(request, tmp_path_factory):
    """The vehicle from its power-on (the boot's own tests)."""
    if request.param == "fake":
        fa = FakeAutopilot(load_sitl_config(), ["udpin:127.0.0.1:0"] * 3, speedup=FAKE_SPEEDUP)
        links = _clients(fa.ports)  # before the start: the first HEARTBEAT (BOOT) reaches them
        fa.start()
        yield Vehicle("fake", _start_clock(links))
        fa.stop()
        assert fa.error is None
    else:
        binary = request.getfixturevalue("arducopter_binary")
        request.getfixturevalue("real_sitl_netns")
        sitl = ArduCopterSitl(
            binary, tmp_path_factory.mktemp("parity") / "sitl", REAL_PARAMS, speedup=BOOT_SPEEDUP
        ).start()
        try:
            links = _clients([sitl.url(0), sitl.url(1), sitl.url(2)])  # SERIAL0 first: it starts the clock
            yield Vehicle("real", _start_clock(links))
        finally:
            sitl.stop()
    for c in links:
        c.close()


@pytest.fixture
def vehicle(booting):
    """The vehicle for the tests after the boot's (they follow those in file order)."""
    return booting.boot_seen()


def test_boot_heartbeat_then_standby(booting):
    """BOOT (1) with base_mode 89 until ArduPilot is ready, then STANDBY (3), 81, STABILIZE."""
    first = booting.links[0].recv("HEARTBEAT", 10.0)
    assert (first.system_status, first.base_mode, first.custom_mode) == (mavlink.MAV_STATE_BOOT, BOOT_BASE_MODE, 0)
    assert (first.type, first.autopilot) == (mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)
    standby = booting.links[0].recv("HEARTBEAT", 10.0, lambda m: m.system_status != mavlink.MAV_STATE_BOOT)
    assert (standby.system_status, standby.base_mode, standby.custom_mode) == (
        mavlink.MAV_STATE_STANDBY,
        STABILIZE_BASE_MODE,
        0,
    )


def test_arming_refused_without_position(booting):
    """ACK FAILED (4) with "Arm: " STATUSTEXTs; GUIDED needs the EKF origin, then a position."""
    gcs = booting.links[1]
    assert gcs.set_mode(4) == mavlink.MAV_RESULT_ACCEPTED  # disarmed: any mode
    hb = gcs.wait_heartbeat(lambda m: m.custom_mode == 4)
    assert (hb.base_mode, hb.system_status) == (GUIDED_BASE_MODE, mavlink.MAV_STATE_STANDBY)
    before = len(gcs.texts)
    assert gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_FAILED
    assert _text_after(gcs, before, lambda t: t.startswith("Arm: ")) is not None
    booting.pace(PROTOCOL_SPEEDUP)  # nothing to see until the origin
    booting.wait_text("EKF3 IMU0 origin set")
    booting.pace(BOOT_SPEEDUP)  # the EKF uses GPS ~20 s of vehicle time after the origin
    before = len(gcs.texts)
    assert gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_FAILED
    assert _text_after(gcs, before, lambda t: t == "Arm: Need Position Estimate") is not None
    assert "EKF3 IMU0 is using GPS" not in gcs.texts


def test_parameters_by_name(vehicle):
    """4.7's names, defaults and types; index 65535 when read by name; no reply if unknown."""
    gcs = vehicle.links[1]
    for name, (value, param_type) in PARAM_DEFAULTS.items():
        gcs.mav.param_request_read_send(1, 1, name.encode(), -1)
        pv = gcs.recv("PARAM_VALUE", 5.0, lambda m, name=name: m.param_id == name)
        assert pv is not None, name
        assert (pv.param_value, pv.param_type, pv.param_index) == (
            pytest.approx(value, abs=1e-6),
            param_type,
            PARAM_INDEX_BY_NAME,
        ), name
    for name in NOT_IN_4_7:  # all asked at once, each given the same 0.5 s to answer
        gcs.mav.param_request_read_send(1, 1, name.encode(), -1)
    reply = gcs.recv("PARAM_VALUE", 0.5, lambda m: m.param_id in NOT_IN_4_7)
    assert reply is None, reply.param_id


def test_parameter_set_is_echoed_on_every_active_link(vehicle):
    gcs, other = vehicle.links[1], vehicle.links[2]
    other.heartbeat()  # a ground station's 1 Hz presence, as a real one keeps it up
    for name, value, restore in (("SIM_WIND_T", 1.0, 0.0), ("SIM_GPS1_GLTCH_X", 0.0, 0.0), ("SIM_WIND_SPD", 0.5, 0.0)):
        gcs.mav.param_set_send(1, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32)
        for client in (gcs, other):
            pv = client.recv("PARAM_VALUE", 5.0, lambda m, name=name: m.param_id == name)
            assert pv is not None and (pv.param_value, pv.param_index) == (pytest.approx(value), PARAM_INDEX_BY_NAME), (
                name
            )
        assert gcs.set_param(name, restore) == pytest.approx(restore)


def test_nothing_streamed_unasked(vehicle):
    """A link nobody asked anything of: HEARTBEAT at 1 Hz, texts, TIMESYNC, param echoes."""
    (seen,) = vehicle.collect(10.0, vehicle.links[2])
    types = {m.get_type() for m in seen}
    assert types <= STREAMED_UNASKED and "HEARTBEAT" in types
    assert 9 <= sum(m.get_type() == "HEARTBEAT" for m in seen) <= 11


@pytest.mark.parametrize("group", list(STREAM_GROUPS), ids=[STREAM_RATE_PARAM[g] for g in STREAM_GROUPS])
def test_request_data_stream_groups_per_link(vehicle, group):
    """REQUEST_DATA_STREAM at 10 Hz on link 2: the group's messages there only, at 10 Hz,
    and that link's MAV3_<group> rate parameter set to 10."""
    observed, other = vehicle.links[2], vehicle.links[0]
    required, also = STREAM_GROUPS[group]
    observed.mav.request_data_stream_send(1, 1, group, 10, 1)
    seen, on_other = vehicle.collect(3.0, observed, other)
    other_types = {m.get_type() for m in on_other}
    rate_param = observed.param(f"MAV3_{STREAM_RATE_PARAM[group]}")
    other_rate = observed.param(f"MAV1_{STREAM_RATE_PARAM[group]}")
    observed.mav.request_data_stream_send(1, 1, group, 0, 0)
    vehicle.collect(1.0, observed)  # the stop reaches it
    (after,) = vehicle.collect(2.0, observed)
    after = {m.get_type() for m in after}
    counts = {t: sum(m.get_type() == t for m in seen) for t in {m.get_type() for m in seen}}
    group_types = set(counts) - STREAMED_UNASKED
    assert required <= group_types <= required | also
    for t in required:
        assert 25 <= counts[t] <= 35, (t, counts[t])  # 10 Hz for 3 s of vehicle time
    assert not other_types & group_types
    assert (rate_param, other_rate) == (10.0, 0.0)
    assert after <= STREAMED_UNASKED


def test_message_interval_is_per_link(vehicle):
    observed, other = vehicle.links[2], vehicle.links[0]
    assert observed.set_rate(mavlink.MAVLINK_MSG_ID_ATTITUDE, 20) == mavlink.MAV_RESULT_ACCEPTED
    seen, on_other = vehicle.collect(2.0, observed, other)
    for client, expected in ((observed, 50000), (other, -1)):
        client.mav.command_long_send(
            1, 1, mavlink.MAV_CMD_GET_MESSAGE_INTERVAL, 0, mavlink.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0
        )
        reply = client.recv("MESSAGE_INTERVAL", 5.0, lambda m: m.message_id == mavlink.MAVLINK_MSG_ID_ATTITUDE)
        assert reply is not None and reply.interval_us == expected
    assert (
        observed.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, -1)
        == mavlink.MAV_RESULT_ACCEPTED
    )
    assert (
        observed.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 12345, 100000) == mavlink.MAV_RESULT_DENIED
    )  # no such message
    # 20 Hz by the messages' own stamps: counting what arrived while another link's clock
    # advanced 2 s missed the edges by a message or two on a loaded host (36 of 40)
    stamps = [m.time_boot_ms / 1000.0 for m in seen if m.get_type() == "ATTITUDE"]
    assert len(stamps) >= 30 and stamps[-1] - stamps[0] >= 1.5, stamps
    assert (len(stamps) - 1) / (stamps[-1] - stamps[0]) == pytest.approx(20.0, rel=0.05)
    assert not any(m.get_type() == "ATTITUDE" for m in on_other)


def test_arm_take_off_land_heartbeats(vehicle):
    """Once the EKF uses GPS: armed on the ground STANDBY 217, flying ACTIVE (4) 217, and
    after LAND's touchdown disarmed 89 with MOT_THST_HOVER saved (PARAM_VALUE)."""
    gcs = vehicle.links[1]
    vehicle.wait_text("EKF3 IMU0 is using GPS")
    t_ready = vehicle.now()
    before = len(gcs.texts)
    while gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) != mavlink.MAV_RESULT_ACCEPTED:
        assert vehicle.now() < t_ready + 5.0  # the real firmware may need its next pre-arm pass
        vehicle.wait_until(vehicle.now() + 1.0)
    assert _text_after(gcs, before, lambda t: t == "Arming motors") is not None
    armed = gcs.wait_heartbeat(lambda m: m.base_mode & ARMED)
    assert (armed.base_mode, armed.custom_mode, armed.system_status) == (
        GUIDED_BASE_MODE | ARMED,
        4,
        mavlink.MAV_STATE_STANDBY,
    )
    assert gcs.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 3.0) == mavlink.MAV_RESULT_ACCEPTED
    flying = gcs.wait_heartbeat(lambda m: m.system_status == mavlink.MAV_STATE_ACTIVE, 20.0)
    assert flying is not None and flying.base_mode == GUIDED_BASE_MODE | ARMED
    vehicle.wait_until(vehicle.now() + 8.0)
    before = len(gcs.texts)
    assert gcs.set_mode(9) == mavlink.MAV_RESULT_ACCEPTED
    landing = _until(gcs, lambda m: m.get_type() == "HEARTBEAT" and not m.base_mode & ARMED, 60.0)
    landed = landing[-1]
    assert (landed.base_mode, landed.custom_mode, landed.system_status) == (
        GUIDED_BASE_MODE,
        9,
        mavlink.MAV_STATE_STANDBY,
    )
    assert _text_after(gcs, before, lambda t: t == "Disarming motors") is not None
    saved = [m for m in landing if m.get_type() == "PARAM_VALUE" and m.param_id == "MOT_THST_HOVER"]
    saved = saved or [gcs.recv("PARAM_VALUE", 5.0, lambda m: m.param_id == "MOT_THST_HOVER")]
    assert (
        saved[0] is not None and saved[0].param_index == PARAM_INDEX_BY_NAME and 0.125 <= saved[0].param_value <= 0.6875
    )
