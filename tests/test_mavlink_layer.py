"""The companion's MAVLink layer against a plain-pymavlink peer over loopback UDP."""

from __future__ import annotations

import math
import os
import time

import pytest
from mavlink_peer import Peer, free_udp_port

from stwind_companion.config import load_config
from stwind_companion.control import AttitudeThrustCommand, ThrustMapping
from stwind_companion.frames import GRAVITY_M_S2, euler_from_quaternion
from stwind_companion.mavlink import (
    CommandFailed,
    EngageRefused,
    LinkError,
    SetpointEncoder,
    TxStatus,
    VehicleLink,
    load_signing_key,
    parse_url,
)
from stwind_companion.mavlink.commands import SetMode, run_blocking

FAST = {
    "mavlink": {"command_timeout_s": 0.2, "command_retries": 2, "mode_confirm_timeout_s": 0.3, "param_timeout_s": 0.2}
}


@pytest.fixture
def config():
    return load_config(overrides=FAST)


@pytest.fixture
def connect(config):
    """connect(**peer_options) -> (vehicle, peer) over loopback UDP, closed after the test."""
    opened = []

    def _connect(**opts):
        port = free_udp_port()
        vehicle = VehicleLink.open(config, f"udpin:127.0.0.1:{port}")
        peer = Peer(port, **opts)
        peer.start()
        opened.append((vehicle, peer))
        return vehicle, peer

    yield _connect
    for vehicle, peer in opened:
        peer.stop()
        vehicle.close()


def pump_for(vehicle, seconds: float) -> list:
    samples, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        s = vehicle.pump(0.01)
        if s is not None:
            samples.append(s)
    return samples


def test_parse_url_accepts_link_forms_and_rejects_others():
    assert parse_url("udpin:0.0.0.0:14550", 57600).device == "udpin:0.0.0.0:14550"
    assert parse_url("tcp:127.0.0.1:5760", 57600).is_serial is False
    s = parse_url("serial:/dev/ttyAMA0:921600", 57600)
    assert (s.device, s.baud, s.is_serial) == ("/dev/ttyAMA0", 921600, True)
    s = parse_url("/dev/serial0,115200", 57600)
    assert (s.device, s.baud) == ("/dev/serial0", 115200)
    assert parse_url("/dev/ttyUSB0", 57600).baud == 57600
    for bad in ("flight.tlog", "udpin:14550", "serial:ttyAMA0:9600", "tcp:host:notaport", ""):
        with pytest.raises(LinkError, match="bad"):
            parse_url(bad, 57600)


def test_signing_key_file_raw_hex_and_permissions(tmp_path):
    raw = bytes(range(32))
    p = tmp_path / "key.bin"
    p.write_bytes(raw)
    os.chmod(p, 0o600)
    assert load_signing_key(p) == raw
    h = tmp_path / "key.hex"
    h.write_text(raw.hex() + "\n")
    os.chmod(h, 0o600)
    assert load_signing_key(h) == raw
    os.chmod(h, 0o644)
    with pytest.raises(LinkError, match="chmod 600"):
        load_signing_key(h)
    short = tmp_path / "short"
    short.write_bytes(b"abc")
    os.chmod(short, 0o600)
    with pytest.raises(LinkError, match="32 raw bytes"):
        load_signing_key(short)


def test_companion_heartbeat_identity_and_mavlink2(connect):
    vehicle, peer = connect()
    vehicle.wait_heartbeat(2.0)
    pump_for(vehicle, 0.2)
    beats = peer.of_type("HEARTBEAT")
    assert beats, "the peer never saw the companion's heartbeat"
    hb = beats[0]
    assert (hb.type, hb.autopilot, hb.get_srcComponent(), hb.get_srcSystem()) == (18, 8, 191, 1)
    assert hb.get_msgbuf()[0] == 0xFD  # MAVLink 2 magic
    assert vehicle.decoder.status.mode == "STABILIZE"


def test_no_heartbeat_from_target_names_the_sysid_heard(connect):
    vehicle, _ = connect(sysid=7)
    with pytest.raises(LinkError, match="heard sysid 7"):
        vehicle.wait_heartbeat(0.5)


def test_stream_setup_checks_acks_and_falls_back(connect, config):
    vehicle, peer = connect(deny_intervals=(193,))
    vehicle.wait_heartbeat(2.0)
    report = vehicle.setup_streams(config.mavlink.streams)
    assert report.interval_result["ATTITUDE"] == "ACCEPTED"
    assert report.interval_result["EKF_STATUS_REPORT"] == "DENIED"
    assert report.fallback_streams == {12: config.mavlink.streams.ekf_status_report_hz}
    pump_for(vehicle, 0.2)
    assert peer.intervals[30] == pytest.approx(20000.0)
    assert peer.intervals[32] == pytest.approx(20000.0)
    assert peer.data_streams == {12: 2}
    samples = pump_for(vehicle, 0.3)
    assert len(samples) > 5
    assert samples[-1].state.position_ned == (0.0, 0.0, -2.0)


def test_set_mode_confirmed_by_heartbeat(connect):
    vehicle, peer = connect()
    vehicle.wait_heartbeat(2.0)
    tx = vehicle.execute(SetMode(4, 0.2, 2, 0.3, vehicle.decoder))
    assert tx.status is TxStatus.DONE and tx.acked
    assert vehicle.decoder.status.custom_mode == 4 and peer.mode == 4


def test_acked_mode_change_that_does_not_stick_fails_clearly(connect):
    vehicle, peer = connect(stick_modes=False)
    vehicle.wait_heartbeat(2.0)
    tx = vehicle.set_mode(9)
    t0 = time.monotonic()
    while tx.pending:
        vehicle.pump(0.02)
    assert tx.status is TxStatus.FAILED
    assert "HEARTBEAT shows STABILIZE" in tx.error and "3 tries" in tx.error
    sets = [m for m in peer.of_type("COMMAND_LONG") if m.command == 176]
    assert len(sets) == 3  # first try + 2 retries
    assert time.monotonic() - t0 < 3 * 0.3 + 0.5


def test_unacked_mode_change_confirmed_by_heartbeat_alone(connect):
    vehicle, peer = connect(ack_commands=False)
    vehicle.wait_heartbeat(2.0)
    tx = vehicle.set_mode(5)
    while tx.pending:
        vehicle.pump(0.02)
    assert tx.status is TxStatus.DONE and not tx.acked and not tx.legacy_sent and peer.mode == 5


def test_ignored_do_set_mode_falls_back_to_legacy_set_mode(connect):
    vehicle, peer = connect(ignore_commands=(176,))
    vehicle.wait_heartbeat(2.0)
    tx = vehicle.set_mode(5)
    while tx.pending:
        vehicle.pump(0.02)
    assert tx.status is TxStatus.DONE and tx.legacy_sent and not tx.acked
    assert len([m for m in peer.of_type("COMMAND_LONG") if m.command == 176]) == 3
    assert peer.of_type("SET_MODE") and peer.mode == 5


def test_arm_refusal_reports_the_prearm_text(connect):
    vehicle, _ = connect(arm_refusal="PreArm: Need Position Estimate")
    vehicle.wait_heartbeat(2.0)
    with pytest.raises(CommandFailed, match="arm: FAILED.*PreArm: Need Position Estimate"):
        run_blocking(vehicle, vehicle.arm())


def test_arm_confirmed_by_heartbeat(connect):
    vehicle, peer = connect()
    vehicle.wait_heartbeat(2.0)
    tx = vehicle.arm()
    while tx.pending:
        vehicle.pump(0.02)
    assert tx.status is TxStatus.DONE and peer.armed and vehicle.decoder.status.armed


def test_params_read_unknown_and_set(connect):
    vehicle, peer = connect()
    vehicle.wait_heartbeat(2.0)
    assert vehicle.read_param("MOT_THST_HOVER").value == pytest.approx(0.39)
    assert vehicle.read_hover_throttle() == pytest.approx(0.39)
    assert vehicle.read_angle_max_rad() == pytest.approx(math.radians(45.0))
    with pytest.raises(CommandFailed, match="no PARAM_VALUE after 3 tries"):
        vehicle.read_param("NOT_A_PARAM")
    assert vehicle.check_guid_options(False) == 8


def test_guid_options_without_bit3_refuses_or_sets(connect):
    vehicle, peer = connect(params={"GUID_OPTIONS": 0.0, "ATC_ANGLE_MAX": 30.0})
    vehicle.wait_heartbeat(2.0)
    with pytest.raises(
        EngageRefused, match=r"GUID_OPTIONS is 0: without bit 3 \(value 8\).*climb rate.*set GUID_OPTIONS to 8"
    ):
        vehicle.check_guid_options(False)
    assert peer.params["GUID_OPTIONS"] == 0.0
    assert vehicle.check_guid_options(True) == 8
    assert peer.params["GUID_OPTIONS"] == 8.0
    # 4.7 naming: no ANGLE_MAX, ATC_ANGLE_MAX in degrees
    assert vehicle.read_angle_max_rad() == pytest.approx(math.radians(30.0))


def test_setpoint_on_the_wire(connect, config):
    vehicle, peer = connect()
    vehicle.wait_heartbeat(2.0)
    mapping = ThrustMapping.from_hover_throttle(config.vehicle.mass_kg, 0.39)
    encoder = SetpointEncoder.from_config(config, mapping)
    weight = config.vehicle.mass_kg * GRAVITY_M_S2
    cmd = AttitudeThrustCommand(math.radians(10.0), math.radians(-5.0), math.radians(170.0), weight)
    sp = encoder.encode(cmd)
    vehicle.send_setpoint(sp, 123456)
    pump_for(vehicle, 0.2)
    got = peer.of_type("SET_ATTITUDE_TARGET")
    assert len(got) == 1
    m = got[0]
    assert m.type_mask == 7 and m.time_boot_ms == 123456 and (m.target_system, m.target_component) == (1, 1)
    roll, pitch, yaw = euler_from_quaternion(m.q)
    assert (roll, pitch, yaw) == pytest.approx((math.radians(10.0), math.radians(-5.0), math.radians(170.0)), abs=1e-6)
    # docs/method.md#thrust-mapping: linear, boost accounted for: T cos(tilt) / T_max with T_max = m g / hover
    tilt = math.acos(math.cos(roll) * math.cos(pitch))
    assert m.thrust == pytest.approx(0.39 * math.cos(tilt), rel=1e-6)


def test_encoder_limits_every_command(config):
    mapping = ThrustMapping.from_hover_throttle(config.vehicle.mass_kg, 0.39)
    enc = SetpointEncoder.from_config(config, mapping)
    amax = config.limits.angle_max_rad
    sp = enc.encode(AttitudeThrustCommand(math.radians(70.0), math.radians(20.0), 7.0, 100.0))
    assert math.acos(math.cos(sp.roll) * math.cos(sp.pitch)) == pytest.approx(amax, abs=1e-9)
    assert sp.roll > 0 and sp.pitch > 0  # direction kept
    assert sp.thrust_n == config.limits.thrust_max_n and 0.0 <= sp.thrust_normalized <= 1.0
    assert -math.pi <= sp.yaw < math.pi
    low = enc.encode(AttitudeThrustCommand(0.0, 0.0, 0.0, -5.0))
    assert low.thrust_n == config.limits.thrust_min_n
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="not finite"):
            enc.encode(AttitudeThrustCommand(bad, 0.0, 0.0, 10.0))
    # the unscaled thrust is independent of the scale applied (estimator fixed point)
    mapping.scale = 1.1
    sp2 = enc.encode(AttitudeThrustCommand(0.1, 0.0, 0.0, 10.0))
    assert enc.produced_thrust_n(sp2) == pytest.approx(10.0)
    assert enc.unscaled_thrust_n(sp2) == pytest.approx(10.0 / 1.1)


def test_signed_link_rejects_unsigned_and_accepts_signed(tmp_path):
    key = bytes(range(1, 33))
    key_file = tmp_path / "key"
    key_file.write_bytes(key)
    key_file.chmod(0o600)
    config = load_config(overrides={**FAST, "mavlink": {**FAST["mavlink"], "signing_key_file": str(key_file)}})
    port = free_udp_port()
    vehicle = VehicleLink.open(config, f"udpin:127.0.0.1:{port}")
    assert vehicle.link.signed
    unsigned = Peer(port)
    unsigned.start()
    try:
        with pytest.raises(LinkError, match="no HEARTBEAT"):
            vehicle.wait_heartbeat(0.4)
        assert vehicle.link.counters["bad_data"] > 0
    finally:
        unsigned.stop()
    signed = Peer(port, signing_key=key)
    signed.start()
    try:
        vehicle.wait_heartbeat(2.0)
        pump_for(vehicle, 0.2)
        beats = signed.of_type("HEARTBEAT")
        assert beats and all(b.get_signed() for b in beats)
    finally:
        signed.stop()
        vehicle.close()


def test_tlog_holds_both_directions_and_reads_back(config, tmp_path):
    from pymavlink import mavutil

    port = free_udp_port()
    path = tmp_path / "flight.tlog"
    vehicle = VehicleLink.open(config, f"udpin:127.0.0.1:{port}", tlog_path=path)
    peer = Peer(port)
    peer.start()
    try:
        vehicle.wait_heartbeat(2.0)
        vehicle.setup_streams(config.mavlink.streams)
        pump_for(vehicle, 0.2)
        vehicle.send_statustext("INFO", "tlog test")
    finally:
        peer.stop()
        vehicle.close()
    log = mavutil.mavlink_connection(str(path))
    seen: dict[tuple[str, int], int] = {}
    while (m := log.recv_match()) is not None:
        key = (m.get_type(), m.get_srcComponent())
        seen[key] = seen.get(key, 0) + 1
    assert seen[("HEARTBEAT", 1)] >= 1 and seen[("HEARTBEAT", 191)] >= 1
    assert seen[("ATTITUDE", 1)] > 3 and seen[("COMMAND_LONG", 191)] >= 5 and seen[("STATUSTEXT", 191)] == 1


def test_other_components_heartbeats_are_not_the_vehicle_mode(connect):
    vehicle, peer = connect(gimbal_heartbeat=True, mode=4)
    vehicle.wait_heartbeat(2.0)
    pump_for(vehicle, 0.3)
    assert vehicle.decoder.status.custom_mode == 4 and vehicle.decoder.heartbeat_count >= 3
    assert vehicle.link.counters["other_component"] >= 3


def test_an_ack_addressed_to_someone_else_does_not_confirm(connect):
    vehicle, peer = connect(ack_target=(255, 190), ignore_commands=())
    vehicle.wait_heartbeat(2.0)
    tx = vehicle.submit(SetMode(4, 0.2, 0, 0.3, vehicle.decoder))
    while tx.pending:
        vehicle.pump(0.02)
    # the peer changed mode, so the heartbeat confirms it; the foreign ACK did not count
    assert tx.status is TxStatus.DONE and not tx.acked and peer.mode == 4


def test_cancelled_transaction_is_never_resent(connect):
    vehicle, peer = connect(ignore_commands=(176,))
    vehicle.wait_heartbeat(2.0)
    tx = vehicle.set_mode(9)
    pump_for(vehicle, 0.1)
    tx.cancel("pilot took over")
    pump_for(vehicle, 1.5)
    assert tx.status is TxStatus.FAILED and "cancelled" in tx.error and tx not in vehicle.active
    assert len([m for m in peer.of_type("COMMAND_LONG") if m.command == 176]) == 1 and not peer.of_type("SET_MODE")
