"""The companion against the real ArduCopter firmware under faults (SITL, 3 kg "+" frame).

``stwind-companion run --engage auto --mission circle`` flies in its own process, as a
user runs it, while the test breaks things around it: the link (cut for 1 s and 5 s by
``mavlink_relay``), the process (SIGTERM mid-flight), the link's integrity (MAVLink 2
signing against an unsigned sender on the same stream) and the weather and the GPS
(turbulence, a 5 m GPS glitch). Every figure is in vehicle time: the companion's
``cycles.csv`` / ``events.csv``, the firmware's telemetry (``time_boot_ms``) and its
DataFlash log.
"""

from __future__ import annotations

import hashlib
import json
import math
import signal
import time
from dataclasses import dataclass

import numpy as np
import pytest
from mavlink_relay import MavlinkRelay, Pause
from pymavlink import DFReader, mavutil
from real_sitl_harness import COMPANION_3KG, SITL_PARAMS, CompanionRun, ground_station, start_companion, write_config
from real_sitl_watch import (
    ALARM_3KG,
    EARTH_RADIUS_M,
    MODE_GUIDED,
    MODE_LAND,
    WIND_M_S,
    Watch,
    assert_setpoints_within_limits,
    q_tilt_deg,
    real_speedup,
    set_param_confirmed,
    state_changes,
    tilt_deg,
    wall_bound_s,
    window,
    wrap_deg,
    xy_error,
)

from sitl.ardupilot import ArduCopterSitl
from stwind_companion.config import load_config

pytestmark = pytest.mark.real_sitl

mavlink = mavutil.mavlink


# --- 1. link loss ------------------------------------------------------------------------


@dataclass
class LinkLossFlight:
    run: CompanionRun
    config: object
    watch: Watch
    short: Pause
    long: Pause
    guid_timeout_s: float


@pytest.fixture(scope="module", params=[0.5], ids=["guid-timeout-0.5s"])
def link_loss_flight(request, arducopter_binary, real_sitl_netns, tmp_path_factory):
    """One circle in a 5 m/s wind through the relay on SERIAL0: the link cut for 1 s at
    8 s into the circle, then for 5 s at 20 s; a ground station on SERIAL1 watches.
    GUID_TIMEOUT at the deploy guide's 0.5 s: the companion resumes a levelled vehicle
    (ArduCopter's default 3 s holds the last target through the 1 s cut, as
    docs/arducopter.md#guided-timeout records)."""
    work = tmp_path_factory.mktemp("link-loss")
    params = {**SITL_PARAMS, "SIM_WIND_SPD": WIND_M_S, "GUID_TIMEOUT": request.param}
    with (
        ArduCopterSitl(arducopter_binary, work / "sitl", params, speedup=real_speedup()) as sitl,
        MavlinkRelay(("127.0.0.1", sitl.port(0))) as relay,
    ):
        config = write_config(work, COMPANION_3KG, ALARM_3KG)
        run = start_companion(
            work, relay.url, config, "--engage", "auto", "--mission", "circle", speedup=real_speedup()
        )
        try:
            assert relay.connected.wait(30.0), run.output[-2000:]
            watch = Watch(ground_station(sitl, serial=1), run)
            watch.stream(mavlink.MAVLINK_MSG_ID_ATTITUDE, 20.0)
            watch.stream(mavlink.MAVLINK_MSG_ID_ATTITUDE_TARGET, 20.0)
            guid_timeout_s = watch.gcs.param("GUID_TIMEOUT")
            t_tracking = watch.text("STW TRACKING")
            short = relay.pause(1.0, start_s=t_tracking + 8.0)
            long = relay.pause(5.0, start_s=t_tracking + 20.0)
            watch.until(lambda t, m: long.done.is_set() and t >= long.ended_s + 3.0)
            run.wait(timeout_s=wall_bound_s(60.0))
        finally:
            run.kill()
    assert relay.error is None, relay.error
    assert guid_timeout_s == pytest.approx(request.param)
    return LinkLossFlight(run, config, watch, short, long, guid_timeout_s)


def levelled_at(f: LinkLossFlight, cut: Pause) -> float | None:
    """What ATTITUDE_TARGET shows during ``cut``: the companion's last target (leaning into
    the wind) held for GUID_TIMEOUT, then level (ArduCopter ``ModeGuided::angle_control_run``).
    The vehicle time the level-out began, None if the link came back first."""
    timeout = f.guid_timeout_s
    targets = [
        (m.time_boot_ms / 1000.0, q_tilt_deg(m.q)) for m in f.watch.series("ATTITUDE_TARGET", cut.began_s, cut.ended_s)
    ]
    hold_s = min(timeout, cut.duration_s)
    held = np.array([a for t, a in targets if t < cut.began_s + hold_s - 0.1])
    assert len(held) >= 15 * (hold_s - 0.1) and held.min() > 4.0, held
    assert held.max() - held.min() < 0.3  # held (the last step still settling through the shaping)
    if timeout >= cut.duration_s:
        assert min(a for _, a in targets) > held.min() - 0.2, targets
        return None
    t_level = next(t for t, a in targets if a < held.min() - 0.2)
    assert t_level - cut.began_s == pytest.approx(timeout, abs=0.15)
    levelled = np.array([a for t, a in targets if t >= t_level + 0.5])  # ATC_INPUT_TC shapes the step
    assert levelled.size == 0 or levelled.max() < 0.5, levelled
    return t_level


def test_link_loss_1s_companion_resumes_tracking(link_loss_flight):
    """1 s without telemetry: LINK_LOST, then TRACKING again from the vehicle's state
    (still flying the last target, or levelled); every setpoint finite and inside the
    limits, the thrust nowhere near them, and the circle tracked again."""
    f = link_loss_flight
    cut = f.short
    assert cut.ended_s - cut.began_s == pytest.approx(1.0, abs=0.05)
    assert cut.dropped["down"] >= 40  # 1 s of 50 Hz ATTITUDE + LOCAL_POSITION_NED lost
    t_level = levelled_at(f, cut)
    assert (t_level is None) == (f.guid_timeout_s >= 1.0)
    changes = state_changes(f.run)
    lost = [(t, s) for t, s in changes if cut.began_s - 0.1 <= t <= cut.ended_s + 0.5]
    assert [s.split(":")[0] for _, s in lost] == ["TRACKING -> LINK_LOST", "LINK_LOST -> TRACKING"], changes
    assert "link back after 1.0 s" in lost[1][1]

    c = f.run.cycles()
    assert_setpoints_within_limits(c, f.config)
    back = window(c, cut.ended_s, f.long.began_s)
    assert back.sum() >= 45 * (f.long.began_s - cut.ended_s)  # tracking, one cycle per 50 Hz sample
    assert (c["commanding"][back] == 1).all()
    limits = load_config(f.config).limits
    margin = 0.05 * (limits.thrust_max_n - limits.thrust_min_n)
    after = window(c, cut.ended_s, cut.ended_s + 5.0)
    thrust = c["cmd_thrust_n"][after]
    assert thrust.min() > limits.thrust_min_n + margin and thrust.max() < limits.thrust_max_n - margin, (
        thrust.min(),
        thrust.max(),
    )
    err = xy_error(c)
    print(
        f"\nGUID_TIMEOUT {f.guid_timeout_s:g} s: error after the 1 s cut: peak "
        f"{err[window(c, cut.ended_s, cut.ended_s + 3.0)].max():.3f} m, then "
        f"{err[window(c, cut.ended_s + 3.0, f.long.began_s)].max():.3f} m"
    )
    assert err[window(c, cut.ended_s, cut.ended_s + 3.0)].max() < 0.3
    assert err[window(c, cut.ended_s + 3.0, f.long.began_s)].max() < 0.10


def test_link_loss_5s_guid_timeout_levels_then_companion_lands(link_loss_flight):
    """5 s without telemetry: ArduCopter flies the last target for GUID_TIMEOUT, then
    levels (attitude target roll/pitch 0) and stays in GUIDED; once the link is back the
    companion requests LAND (it requests nothing while the link is down), confirmed by
    HEARTBEAT, and the vehicle lands."""
    f = link_loss_flight
    cut, w = f.long, f.watch
    assert cut.ended_s - cut.began_s == pytest.approx(5.0, abs=0.05)
    assert levelled_at(f, cut) is not None
    attitude = w.series("ATTITUDE", cut.ended_s - 1.0, cut.ended_s)
    assert attitude and max(tilt_deg(m.roll, m.pitch) for m in attitude) < 1.0
    # the watcher dates a heartbeat by its newest telemetry (GLOBAL_POSITION_INT at
    # 10 Hz): one arriving just after the cut can carry a stamp up to 0.1 s before its end
    stamp_resolution_s = 0.15
    during = w.series("HEARTBEAT", cut.began_s, cut.ended_s - stamp_resolution_s)
    assert len(during) >= 4 and all(m.custom_mode == MODE_GUIDED for m in during)

    land_beats = [t for t, m in w.heard if m.get_type() == "HEARTBEAT" and m.custom_mode == MODE_LAND]
    assert land_beats and cut.ended_s - stamp_resolution_s <= land_beats[0] <= cut.ended_s + 2.0, (
        land_beats[:1],
        cut.ended_s,
    )
    changes = state_changes(f.run)
    landing = [(t, s) for t, s in changes if s.startswith("LINK_LOST -> LANDING")]
    assert landing and landing[0][0] >= cut.ended_s and "(> 2 s)" in landing[0][1], changes
    assert "LAND confirmed by HEARTBEAT" in [e["text"] for e in f.run.events()]
    assert f.run.returncode == 0, f.run.output[-2000:]
    assert f.run.summary["outcome"].startswith("landed"), f.run.summary


# --- 2. SIGTERM --------------------------------------------------------------------------


def test_sigterm_mid_flight_lands_and_exits_0(real_sitl, tmp_path):
    """SIGTERM to ``run`` 5 s into the circle: LAND shows in the firmware's HEARTBEAT
    within 2 s, ``run`` exits 0 saying so, and the vehicle goes on down."""
    sitl = real_sitl({**SITL_PARAMS, "SIM_WIND_SPD": WIND_M_S})
    config = write_config(tmp_path, COMPANION_3KG, ALARM_3KG)
    run = start_companion(
        tmp_path, sitl.url(0), config, "--engage", "auto", "--mission", "circle", speedup=real_speedup()
    )
    try:
        watch = Watch(ground_station(sitl, serial=1), run)
        watch.stream(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10.0)
        t_tracking = watch.text("STW TRACKING")
        watch.until_time(t_tracking + 5.0)
        beat = watch.series("HEARTBEAT")[-1]
        assert beat.custom_mode == MODE_GUIDED and beat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        t_signal = watch.t
        run.process.send_signal(signal.SIGTERM)
        watch.until(
            lambda t, m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and m.custom_mode == MODE_LAND,
            vehicle_s=10.0,
        )
        t_land = watch.t
        assert run.wait(timeout_s=30.0) == 0, run.output[-2000:]
        ground = watch.until(
            lambda t, m: m.get_type() == "GLOBAL_POSITION_INT" and m.relative_alt < 200, vehicle_s=15.0, after_exit=True
        )
    finally:
        run.kill()
    assert t_land - t_signal <= 2.0
    assert ground is not None and watch.t - t_land < 10.0  # LAND descends 2 m at 0.5 m/s
    assert run.summary["outcome"] == "service stopped (SIGTERM received): LAND confirmed", run.summary
    assert "LAND confirmed by HEARTBEAT" in [e["text"] for e in run.events()]
    with open(run.flight_dir() / "summary.json") as f:
        confirmed = json.load(f)["outcome"]["land_confirmed_time_s"]
    # the companion's clock is its newest telemetry, the watcher's its own: a sample apart
    assert t_signal - 0.05 <= confirmed <= t_land + 0.1
    c = run.cycles()
    assert_setpoints_within_limits(c, config)
    assert not (c["commanding"][c["time_s"] > confirmed] == 1).any()  # nothing sent once LAND shows


# --- 3. MAVLink 2 signing ----------------------------------------------------------------

SIGNING_EPOCH_S = 1420070400
"""1 Jan 2015: MAVLink 2 signing timestamps count 10 us from there."""


def rogue_attitude(yaw_rad: float, thrust: float, time_boot_ms: int) -> bytes:
    """An unsigned SET_ATTITUDE_TARGET from another system (sysid 66): level, at ``yaw_rad``."""
    rogue = mavlink.MAVLink(None, srcSystem=66, srcComponent=1)
    q = [math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0)]
    return rogue.set_attitude_target_encode(time_boot_ms, 1, 1, 7, q, 0.0, 0.0, 0.0, thrust).pack(rogue)


def guided_attitude_targets(sitl) -> np.ndarray:
    """(vehicle time s, yaw deg) of every SET_ATTITUDE_TARGET the firmware accepted: its
    DataFlash GUIA record (ArduCopter ``Log_Write_Guided_Attitude_Target`` in ModeGuided::set_angle)."""
    logs = sitl.dataflash_logs()
    assert logs, "SITL wrote no DataFlash log"
    log = DFReader.DFReader_binary(str(logs[-1]))
    rows = []
    while (m := log.recv_match(type="GUIA")) is not None:
        rows.append((m.TimeUS * 1e-6, m.Yaw))
    return np.array(rows)


def test_signed_setpoints_fly_and_unsigned_ones_are_ignored(real_sitl, tmp_path):
    """Key set with SETUP_SIGNING (disarmed, on SERIAL0, which starts SITL's clock); the
    companion flies signed on SERIAL1 through the relay, which injects an unsigned
    SET_ATTITUDE_TARGET of sysid 66 (yaw 90 deg off) at 20 Hz for 5 s into the same
    stream: the firmware accepts every one of the companion's setpoints and none of the
    rogue's. The same rogue frames on SERIAL0 are accepted (ArduPilot's
    ``accept_unsigned_callback`` in GCS_Signing.cpp passes everything on channel 0)."""
    key = hashlib.sha256(b"stwind-companion real-firmware test").digest()
    key_file = tmp_path / "signing.key"
    key_file.write_text(key.hex())
    key_file.chmod(0o600)
    sitl = real_sitl(SITL_PARAMS)
    serial0 = ground_station(sitl, serial=0)
    assert serial0.recv("STATUSTEXT", 30.0, lambda m: "ArduPilot Ready" in m.text) is not None, serial0.texts
    serial0.mav.setup_signing_send(1, 1, list(key), int((time.time() - SIGNING_EPOCH_S) * 1e5))
    beat = serial0.recv("HEARTBEAT", 5.0)
    assert beat is not None and beat.get_header().incompat_flags & mavlink.MAVLINK_IFLAG_SIGNED  # it signs now

    config = write_config(
        tmp_path,
        COMPANION_3KG,
        ALARM_3KG,
        {"mavlink": {"signing_key_file": str(key_file)}},
        {"mission": {"circle": {"duration_s": 20.0}}},
    )
    with MavlinkRelay(("127.0.0.1", sitl.port(1))) as relay:
        run = start_companion(
            tmp_path, relay.url, config, "--engage", "auto", "--mission", "circle", speedup=real_speedup()
        )
        try:
            watch = Watch(serial0, run)
            watch.stream(mavlink.MAVLINK_MSG_ID_ATTITUDE, 20.0)
            watch.stream(mavlink.MAVLINK_MSG_ID_ATTITUDE_TARGET, 10.0)
            t_tracking = watch.text("STW TRACKING")
            hold_yaw = watch.series("ATTITUDE")[-1].yaw
            rogue_yaw = hold_yaw + math.pi / 2.0
            thrust = watch.series("ATTITUDE_TARGET")[-1].thrust
            sent = {"relay": 0, "serial0": 0}

            def rogue(t, msg):
                """One rogue frame per ATTITUDE (20 Hz): into SERIAL1's stream, then on SERIAL0."""
                if msg.get_type() == "ATTITUDE":
                    frame = rogue_attitude(rogue_yaw, thrust, msg.time_boot_ms)
                    if t_tracking + 5.0 <= t < t_tracking + 10.0:
                        relay.inject(frame)
                        sent["relay"] += 1
                    elif t_tracking + 12.0 <= t < t_tracking + 13.0:
                        serial0.conn.write(frame)
                        sent["serial0"] += 1
                return t >= t_tracking + 13.0

            watch.until(rogue)
            assert run.wait(timeout_s=wall_bound_s(60.0)) == 0, run.output[-2000:]
        finally:
            run.kill()
    assert relay.error is None and relay.injected == sent["relay"] >= 90
    sitl.stop()  # closes the DataFlash log
    assert run.summary["outcome"] == "landed and disarmed", run.summary

    accepted = guided_attitude_targets(sitl)
    t, yaw = accepted[:, 0], accepted[:, 1]
    is_rogue = np.abs(wrap_deg(yaw - math.degrees(rogue_yaw))) < 5.0
    is_companion = np.abs(wrap_deg(yaw - math.degrees(hold_yaw))) < 5.0
    c = run.cycles()
    sent_by_companion = assert_setpoints_within_limits(c, config)
    assert is_companion.sum() >= 0.98 * sent_by_companion, (is_companion.sum(), sent_by_companion)
    on_serial1 = (t >= t_tracking + 4.0) & (t < t_tracking + 11.0)
    assert is_companion[on_serial1].sum() >= 300  # the companion flew on through the injection
    assert not is_rogue[on_serial1].any(), t[is_rogue & on_serial1][:5]
    on_serial0 = (t >= t_tracking + 11.5) & (t < t_tracking + 13.5)
    assert is_rogue[on_serial0].sum() == sent["serial0"] >= 15
    tracking = window(c, t_tracking + 5.0, t_tracking + 10.0)
    assert xy_error(c)[tracking].max() < 0.10


# --- 4. turbulence and a GPS glitch ------------------------------------------------------


def glitch_degrees(metres: float, latitude_deg: float) -> tuple[float, float]:
    """SIM_GPS1_GLTCH_X / _Y for ``metres`` north / east: libraries/SITL/SIM_GPS.cpp adds
    them to the reported latitude / longitude as degrees, unscaled."""
    north = math.degrees(metres / EARTH_RADIUS_M)
    east = math.degrees(metres / (EARTH_RADIUS_M * math.cos(math.radians(latitude_deg))))
    return north, east


def innovations(sitl, t0: float, t1: float) -> np.ndarray:
    """EKF3 core 0 GPS position innovations (north, east, m) in a vehicle-time window (XKF3)."""
    log = DFReader.DFReader_binary(str(sitl.dataflash_logs()[-1]))
    rows = []
    while (m := log.recv_match(type="XKF3")) is not None:
        if m.C == 0 and t0 <= m.TimeUS * 1e-6 < t1:
            rows.append((m.IPN, m.IPE))
    return np.array(rows)


def test_turbulence_and_gps_glitch_fly_through(real_sitl, tmp_path):
    """5 m/s wind with SIM_WIND_TURB 2 m/s, and 15 s into the circle the GPS jumps 5 m
    north and 5 m east for 2 s (set over SERIAL1): every setpoint finite and inside the
    limits, no chase of the jump (EKF tracking error under 30 cm, commanded tilt 5 deg
    short of the limit), and the circle within 10 cm again 5 s after."""
    sitl = real_sitl({**SITL_PARAMS, "SIM_WIND_SPD": WIND_M_S, "SIM_WIND_TURB": 2.0})
    config = write_config(tmp_path, COMPANION_3KG, ALARM_3KG)
    run = start_companion(
        tmp_path, sitl.url(0), config, "--engage", "auto", "--mission", "circle", speedup=real_speedup()
    )
    try:
        watch = Watch(ground_station(sitl, serial=1), run)
        watch.stream(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10.0)
        t_tracking = watch.text("STW TRACKING")
        watch.until_time(t_tracking + 15.0)
        north, east = glitch_degrees(5.0, watch.series("GLOBAL_POSITION_INT")[-1].lat * 1e-7)
        set_param_confirmed(watch.gcs, "SIM_GPS1_GLTCH_X", north)
        set_param_confirmed(watch.gcs, "SIM_GPS1_GLTCH_Y", east)
        t_on = watch.t
        watch.until_time(t_on + 2.0)
        set_param_confirmed(watch.gcs, "SIM_GPS1_GLTCH_X", 0.0)
        set_param_confirmed(watch.gcs, "SIM_GPS1_GLTCH_Y", 0.0)
        t_off = watch.t
        assert run.wait(timeout_s=wall_bound_s(60.0)) == 0, run.output[-2000:]
    finally:
        run.kill()
    sitl.stop()  # closes the DataFlash log
    assert run.summary["outcome"].startswith("landed"), run.summary
    assert t_off - t_on == pytest.approx(2.0, abs=0.2)
    innov = innovations(sitl, t_on + 0.5, t_off)
    assert len(innov) and np.abs(innov).max(axis=0).min() > 4.0, innov  # the EKF saw the 5 m jump on both axes

    c = run.cycles()
    assert_setpoints_within_limits(c, config)
    err = xy_error(c)
    glitch = window(c, t_on, t_off + 5.0)
    assert glitch.sum() >= 300
    assert err[glitch].max() < 0.30
    # Chasing a 5 m jump would pin the commanded tilt at the limit (40 deg). The 2 m/s
    # turbulence alone peaks at 20-26 deg in 2 s windows of this flight, and at 32 deg
    # once on a loaded machine (the companion's stalls at 5x): a margin of 5 deg.
    angle_max_deg = load_config(config).limits.angle_max_deg
    assert tilt_deg(c["cmd_roll_rad"][glitch], c["cmd_pitch_rad"][glitch]).max() < angle_max_deg - 5.0
    recovered = window(c, t_off + 5.0, t_off + 15.0)
    assert recovered.sum() >= 450 and err[recovered].max() < 0.10
