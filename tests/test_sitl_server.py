"""The fake ArduCopter seen by a plain pymavlink ground station over loopback.

Identity, modes, arming, take-off / LAND / disarm timings, parameters, message
intervals (signing, fuzz and faults: test_sitl_server_faults.py). Times are SIM times from time_boot_ms.
"""

from __future__ import annotations

import math
import time

import pytest
from sitl_client import FAST_BOOT, Client, fast_config, mavlink

from sitl.autopilot.sim_wind import WIND_START_DELAY_S
from sitl.server import FakeAutopilot
from stwind_companion import frames

HEALTHY_GPS_FLAGS = 831  # 1|2|4|8|16|32|256|512 (autotest wait_ekf_happy)


@pytest.fixture
def vehicle():
    """A vehicle booting on the ground (short timeline), at 20x real time."""
    fa = FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=20.0).start()
    client = Client(fa.port)
    yield fa, client
    client.close()
    fa.stop()
    assert fa.error is None


def _sim_s(msg) -> float:
    return msg.time_boot_ms / 1000.0


def test_heartbeat_identity_and_nothing_streamed_until_asked():
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=40.0) as fa:
        c = Client(fa.port)
        hb = c.wait_heartbeat(lambda m: m.system_status == mavlink.MAV_STATE_STANDBY)
        assert hb is not None
        assert (hb.type, hb.autopilot, hb.custom_mode) == (
            mavlink.MAV_TYPE_QUADROTOR,
            mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
            0,
        )
        assert hb.base_mode & 0b1010001 == 0b1010001 and not hb.base_mode & 128  # 1|16|64, disarmed
        assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
        assert c.conn.flightmode == "STABILIZE" and not c.conn.motors_armed()
        # About 6 s of sim time with no request: only HEARTBEAT, STATUSTEXT, TIMESYNC, and
        # the EKF origin and home once when the origin is set (observed).
        t_end = time.monotonic() + 0.15
        seen = set()
        while time.monotonic() < t_end:
            m = c.recv(timeout_s=0.05)
            if m is not None:
                seen.add(m.get_type())
        assert (
            seen <= {"HEARTBEAT", "STATUSTEXT", "TIMESYNC", "GPS_GLOBAL_ORIGIN", "HOME_POSITION"}
            and "HEARTBEAT" in seen
        )
        c.close()


def test_mode_changes_acks_and_texts(vehicle):
    fa, c = vehicle
    assert c.set_mode(4) == mavlink.MAV_RESULT_ACCEPTED  # disarmed: allowed without position
    assert c.wait_heartbeat(lambda m: m.custom_mode == 4) is not None and c.conn.flightmode == "GUIDED"
    assert c.set_mode(99) == mavlink.MAV_RESULT_FAILED
    assert c.texts[-1] == "No such mode 99"  # sent just before the ACK
    # DO_SET_MODE without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED is DENIED.
    assert c.command(mavlink.MAV_CMD_DO_SET_MODE, 0, 9) == mavlink.MAV_RESULT_DENIED
    # The legacy SET_MODE message changes the mode but gets no ACK (observed).
    c.mav.set_mode_send(1, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 20)
    assert c.wait_heartbeat(lambda m: m.custom_mode == 20) is not None
    assert c.recv("COMMAND_ACK", 0.3) is None
    assert c.command(12345) == mavlink.MAV_RESULT_UNSUPPORTED
    # COMMAND_INT works like COMMAND_LONG.
    c.mav.command_int_send(1, 1, 0, mavlink.MAV_CMD_DO_SET_MODE, 0, 0, 1, 5, 0, 0, 0, 0, 0)
    assert (
        c.recv("COMMAND_ACK", 2.0, lambda m: m.command == mavlink.MAV_CMD_DO_SET_MODE).result
        == mavlink.MAV_RESULT_ACCEPTED
    )
    assert c.wait_heartbeat(lambda m: m.custom_mode == 5) is not None


def test_mode_change_fails_armed_without_position():
    cfg = fast_config(boot={**FAST_BOOT, "ekf_position_s": 30.0})
    with FakeAutopilot(cfg, ["udpin:127.0.0.1:0"], speedup=20.0) as fa:
        c = Client(fa.port)
        assert fa.wait_sim_time(3.0, 5.0)
        assert c.set_mode(0) == mavlink.MAV_RESULT_ACCEPTED
        assert (
            c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_ACCEPTED
        )  # STABILIZE needs no position
        assert c.set_mode(4) == mavlink.MAV_RESULT_FAILED
        assert c.texts[-1] == "Mode change failed: GUIDED requires position"
        assert c.set_mode(20) == mavlink.MAV_RESULT_ACCEPTED  # GUIDED_NOGPS needs none
        assert (
            c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0) == mavlink.MAV_RESULT_ACCEPTED
        )  # landed: disarm allowed
        assert fa.wait_sim_time(fa.firmware.time_boot_s + 0.5)
        assert not fa.firmware.armed
        c.close()


def test_arm_refused_before_ekf_then_takeoff_hold_land_disarm(vehicle):
    fa, c = vehicle
    assert c.set_rate(mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT, 10) == mavlink.MAV_RESULT_ACCEPTED
    assert c.set_rate(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 20) == mavlink.MAV_RESULT_ACCEPTED
    assert c.set_mode(4) == mavlink.MAV_RESULT_ACCEPTED
    assert c.wait_heartbeat(lambda m: m.system_status == mavlink.MAV_STATE_STANDBY) is not None  # booted
    assert c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_FAILED
    assert c.texts[-1].startswith("Arm: ")  # sent just before the ACK
    ekf = c.recv(
        "EKF_STATUS_REPORT", 10.0, lambda m: m.flags & HEALTHY_GPS_FLAGS == HEALTHY_GPS_FLAGS and not m.flags & 1152
    )
    assert ekf is not None
    assert c.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_ACCEPTED
    assert c.wait_heartbeat(lambda m: m.base_mode & 128) is not None and c.conn.motors_armed()

    assert c.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2.0) == mavlink.MAV_RESULT_ACCEPTED
    t_cmd = c.last_time_boot_s  # the samples just before the ACK: within 0.05 s of the command
    lpn = c.recv("LOCAL_POSITION_NED", 20.0, lambda m: m.z < -1.95)
    assert lpn is not None
    climb_s = _sim_s(lpn) - t_cmd
    assert 4.0 < climb_s < 8.0  # real ArduCopter: 5.5 s from the command (reference flight)
    hold = [c.recv("LOCAL_POSITION_NED", 2.0) for _ in range(100)]  # 5 s at 20 Hz
    assert max(abs(m.z + 2.0) for m in hold) < 0.1
    assert max(math.hypot(m.x, m.y) for m in hold) < 0.1

    assert c.set_mode(9) == mavlink.MAV_RESULT_ACCEPTED
    upper = c.recv("LOCAL_POSITION_NED", 10.0, lambda m: m.z > -1.5)
    lower = c.recv("LOCAL_POSITION_NED", 10.0, lambda m: m.z > -0.5)
    rate = (lower.z - upper.z) / (_sim_s(lower) - _sim_s(upper))
    assert rate == pytest.approx(0.5, abs=0.05)  # LAND_SPEED 50 cm/s
    touchdown = c.recv("LOCAL_POSITION_NED", 10.0, lambda m: m.z > -0.01)
    disarmed = c.wait_heartbeat(lambda m: not m.base_mode & 128, 20.0)
    assert disarmed is not None and c.conn.flightmode == "LAND"
    delay = c.last_time_boot_s - _sim_s(touchdown)  # sim time of the samples before that heartbeat
    assert 1.5 < delay < 3.1  # observed: disarmed ~2 s after touchdown (+ up to 1 s heartbeat period)
    assert fa.plant.on_ground


def test_parameters_read_set_list(vehicle):
    fa, c = vehicle
    c.mav.param_request_read_send(1, 1, b"GUID_TIMEOUT", -1)
    pv = c.recv("PARAM_VALUE", 2.0, lambda m: m.param_id == "GUID_TIMEOUT")
    assert pv.param_value == pytest.approx(3.0) and pv.param_index == 65535  # read by name: index -1 (observed)
    index = fa.firmware.params.index_of("GUID_TIMEOUT")
    c.mav.param_request_read_send(1, 1, b"", index)
    pv = c.recv("PARAM_VALUE", 2.0, lambda m: m.param_id == "GUID_TIMEOUT")
    assert pv.param_value == pytest.approx(3.0) and pv.param_index == index
    c.mav.param_set_send(1, 1, b"ANGLE_MAX", 3000.0, mavlink.MAV_PARAM_TYPE_INT16)
    pv = c.recv("PARAM_VALUE", 2.0, lambda m: m.param_id == "ANGLE_MAX")
    assert pv.param_value == 3000.0 and pv.param_index == 65535
    assert fa.call(lambda: fa.firmware.pid.angle_max_rad) == pytest.approx(math.radians(30.0))
    c.mav.param_request_read_send(1, 1, b"NO_SUCH_PARAM", -1)
    assert c.recv("PARAM_VALUE", 0.5) is None  # no reply for an unknown name (observed)
    c.mav.param_request_list_send(1, 1)
    values = {}
    while (m := c.recv("PARAM_VALUE", 1.0)) is not None:
        values[m.param_id] = (m.param_index, m.param_count)
        if len(values) == m.param_count:
            break
    count = len(fa.firmware.params)
    assert len(values) == count and sorted(i for i, _ in values.values()) == list(range(count))
    for name in (
        "GUID_OPTIONS",
        "GUID_TIMEOUT",
        "ANGLE_MAX",
        "LAND_SPEED",
        "DISARM_DELAY",
        "MOT_THST_EXPO",
        "MOT_THST_HOVER",
        "WPNAV_SPEED_UP",
        "WPNAV_SPEED_DN",
        "SIM_WIND_SPD",
        "SIM_WIND_DIR",
        "SIM_WIND_TURB",
        "SIM_WIND_FORCE",
        "SIM_WIND_FDIR",
    ):
        assert name in values
    c.mav.param_set_send(1, 1, b"SIM_WIND_FORCE", 3.0, mavlink.MAV_PARAM_TYPE_REAL32)
    assert c.recv("PARAM_VALUE", 2.0, lambda m: m.param_id == "SIM_WIND_FORCE") is not None
    assert fa.wait_sim_time(fa.firmware.time_boot_s + 0.1)
    fx, fy, _ = fa.plant.wind_force_n
    assert fx == pytest.approx(0.0, abs=1e-9) and fy == pytest.approx(3.0)  # SIM_WIND_FDIR 90: east


def _rate_hz(c, msg_type: str, sim_span_s: float) -> float:
    first = c.recv(msg_type, 3.0)
    last, n = first, 0
    while _sim_s(last) - _sim_s(first) < sim_span_s:
        last = c.recv(msg_type, 3.0)
        n += 1
    return n / (_sim_s(last) - _sim_s(first))


def test_message_intervals_change_rates_in_sim_time(vehicle):
    fa, c = vehicle
    assert c.set_rate(mavlink.MAVLINK_MSG_ID_ATTITUDE, 50) == mavlink.MAV_RESULT_ACCEPTED
    assert _rate_hz(c, "ATTITUDE", 2.0) == pytest.approx(50.0, rel=0.03)
    assert c.set_rate(mavlink.MAVLINK_MSG_ID_ATTITUDE, 10) == mavlink.MAV_RESULT_ACCEPTED
    c.recv("ATTITUDE", 1.0)
    assert _rate_hz(c, "ATTITUDE", 2.0) == pytest.approx(10.0, rel=0.03)
    c.mav.command_long_send(
        1, 1, mavlink.MAV_CMD_GET_MESSAGE_INTERVAL, 0, mavlink.MAVLINK_MSG_ID_ATTITUDE, 0, 0, 0, 0, 0, 0
    )
    assert c.recv("MESSAGE_INTERVAL", 2.0).interval_us == 100000
    assert c.set_rate(12345, 10) == mavlink.MAV_RESULT_DENIED  # no such message
    assert c.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 1000) == mavlink.MAV_RESULT_DENIED  # 1 kHz: too fast
    assert c.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 20000, 1) == mavlink.MAV_RESULT_DENIED  # param3 != 0
    assert c.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 30, -2) == mavlink.MAV_RESULT_DENIED
    assert c.set_rate(mavlink.MAVLINK_MSG_ID_ATTITUDE, 0) == mavlink.MAV_RESULT_ACCEPTED  # -1: stop
    t_stop = fa.firmware.time_boot_s
    c.recv("ATTITUDE", 0.2)  # one may have been in flight
    hb = c.wait_heartbeat(lambda m: fa.firmware.time_boot_s > t_stop + 2.0)
    assert hb is not None and c.recv("ATTITUDE", 0.2) is None
    # REQUEST_DATA_STREAM: the POSITION group at 5 Hz.
    c.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_POSITION, 5, 1)
    assert _rate_hz(c, "GLOBAL_POSITION_INT", 2.0) == pytest.approx(5.0, rel=0.05)


def test_local_position_only_once_ekf_has_position():
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=20.0) as fa:
        c = Client(fa.port)
        c.set_rate(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 10)
        c.set_rate(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10)
        gpi = c.recv("GLOBAL_POSITION_INT", 5.0)
        lpn = c.recv("LOCAL_POSITION_NED", 5.0)
        boot = fa.config.autopilot.boot
        assert _sim_s(gpi) < boot.ekf_position_s <= _sim_s(lpn) < boot.ekf_position_s + 0.2
        c.close()


def test_every_supported_message_can_be_requested_and_attitude_target_echoes():
    with FakeAutopilot(fast_config(), ["udpin:127.0.0.1:0"], speedup=10.0, airborne=True) as fa:
        c = Client(fa.port)
        c.position(
            type(
                "Ref",
                (),
                {
                    "position_ned": (1.0, 0.0, -2.0),
                    "velocity_ned": (0.0, 0.0, 0.0),
                    "acceleration_ned": (0.0, 0.0, 0.0),
                    "yaw": 0.0,
                },
            )()
        )
        assert fa.wait_sim_time(fa.firmware.time_boot_s + 0.5)
        for msg_id in sorted(fa.telemetry.builders):
            assert c.request(msg_id) is not None, mavlink.mavlink_map[msg_id].msgname
        imu = c.request(mavlink.MAVLINK_MSG_ID_SCALED_IMU)
        assert imu.zacc == pytest.approx(-1000, abs=30) and abs(imu.xacc) < 100  # near hover: ~1 g up, in mG
        # Full strength at any height (SIM_WIND_T 1), unfiltered (SIM_WIND_TC 0), once SITL
        # lets the wind blow (WIND_START_DELAY_S after boot).
        settings = {"SIM_WIND_T": 1, "SIM_WIND_TC": 0.0, "SIM_WIND_SPD": 5.0, "SIM_WIND_DIR": 270.0}
        fa.call(lambda: [fa.firmware.params.set(name, value) for name, value in settings.items()])
        assert fa.wait_sim_time(max(fa.firmware.time_boot_s, WIND_START_DELAY_S) + 0.5)
        wind = c.request(mavlink.MAVLINK_MSG_ID_WIND)
        assert wind.direction == pytest.approx(270.0, abs=0.5) and wind.speed == pytest.approx(5.0, abs=0.01)
        force = [m for m in (c.request(mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT),) if m is not None]
        assert force and c.last["NAMED_VALUE_FLOAT"].name in ("SIM_WF_N", "SIM_WF_E")
        assert c.set_rate(mavlink.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, 10) == mavlink.MAV_RESULT_ACCEPTED
        target = c.recv("POSITION_TARGET_LOCAL_NED", 2.0)
        assert target.x == pytest.approx(1.0, abs=0.3) and target.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED
        assert c.set_rate(mavlink.MAVLINK_MSG_ID_ATTITUDE_TARGET, 20) == mavlink.MAV_RESULT_ACCEPTED
        q = frames.quaternion_from_euler(0.0, math.radians(-5.0), 0.2)
        t0 = fa.firmware.time_boot_s
        while fa.firmware.time_boot_s < t0 + 0.5:
            c.attitude(q, 0.5)
            time.sleep(0.005)
        echo = c.recv("ATTITUDE_TARGET", 2.0, lambda m: abs(m.q[2] - q[2]) < 1e-6)
        assert echo is not None and echo.q == pytest.approx(list(q), abs=1e-6)
        assert echo.thrust == pytest.approx(fa.plant.hover_throttle, abs=0.1)  # throttle_in of the altitude hold
        assert c.recv("COMMAND_ACK", 0.2) is None  # SET_* messages get no ACK
        c.mav.timesync_send(0, 123456789)
        sync = c.recv("TIMESYNC", 2.0, lambda m: m.ts1 == 123456789)
        assert sync is not None and abs(sync.tc1 * 1e-9 - fa.firmware.time_boot_s) < 1.0  # sim time, ns
        c.close()
