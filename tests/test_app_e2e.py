"""The companion app end to end over loopback MAVLink against the fake ArduCopter.

Each flight runs the real app (:class:`~stwind_companion.app.runner.Flight`: MAVLink
layer, supervisor, controller) against :class:`sitl.server.FakeAutopilot` in the same
process, lock-step (exactly repeatable, as fast as the CPU allows) or at a speed-up
where a link cut needs wall-clock timing. Winds follow docs/method.md#scenarios-and-metrics, timed from the mission
start. Times in assertions are SIM times (time_boot_ms).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from app_flight import Run, e2e_config
from pacing import paced
from sitl_client import FAST_BOOT_EARLY_GPS

from sitl.plant.force_profiles import RampForce
from sitl.server import FakeAutopilot
from stwind_companion.app.demo import EXPECTED_STATES, MissionWind, run_demo
from stwind_companion.config import load_config
from stwind_companion.frames import euler_from_quaternion, quaternion_norm
from stwind_companion.mavlink import EngageRefused, LinkError
from stwind_companion.mavlink.link import mavutil
from stwind_companion.trajectory import Circle

PAPER_CIRCLE_WIND = RampForce((0.0, 5.0, 0.0), 5.0, 2.0)  # paper-circle: 5 N along +y, 0 -> full over 2 s at t = 5 s
# ArduCopter's own position controller on the paper circle, at the tilt 5 N needs (26 deg):
# its steady RMSE (baseline figures of docs/arducopter.md#attitude-and-position-controllers)
ARDUCOPTER_STEADY_RMSE_M = 0.138


def test_demo_end_to_end_with_each_transition(tmp_path):
    code, summary = run_demo(out_dir=tmp_path, plot=True)
    assert code == 0, summary["problems"]
    o = summary["outcome"]
    names = [t[2] for t in o["transitions"]]
    assert names == EXPECTED_STATES
    times = [t[0] for t in o["transitions"]]
    assert times == sorted(times)
    reasons = {t[2]: t[3] for t in o["transitions"]}
    assert reasons["ENGAGING"].startswith("vehicle healthy")
    assert reasons["TAKEOFF"] == "climbing to 2 m"
    assert reasons["TRACKING"].startswith("take-off reached 1.9")
    assert reasons["LANDING"].startswith("wind alarm at 6.")
    assert reasons["DONE"] in ("landed and disarmed", "landed, still armed: disarm from the RC or ground station")
    # ArduCopter's boot: the EKF has a position only ~41.5 s after boot (reference)
    assert times[1] >= 41.5
    assert 0.0 < summary["alarm_delay_s"] <= load_config().alarm.alarm_hold_s + 1.0
    assert o["land_confirmed_time_s"] - o["land_requested_time_s"] < 1.5
    assert o["touchdown_time_s"] > o["land_confirmed_time_s"]
    # at 8 N the vehicle leans ~38 deg on the ground: ArduCopter's land detector does not fire
    # (docs/arducopter.md#land-and-the-land-detector)
    assert o["landed_still_armed"]
    m = summary["metrics"]
    assert m["rmse_steady_m"] < 0.02 and m["force_relative_error"] < 0.05
    assert summary["connect"]["guid_options"] == 8  # the demo vehicle boots with 0; the companion set bit 3
    assert os.path.getsize(summary["figure"]) > 20000
    assert summary["wall_time_s"] < 60.0


def test_paper_circle_5n_over_mavlink(tmp_path):
    """paper-circle at 5 N: steady RMSE <= 2 cm, within 1.5x of the in-process
    simulator, better than the fake autopilot's own position controller and than real
    ArduCopter's figure; the force estimate within 5 % of the truth."""
    from stwind_companion.simulation import compute_metrics, get_scenario, run_scenario

    cfg = e2e_config()
    run = Run(tmp_path / "companion", cfg, mission="circle", profile=PAPER_CIRCLE_WIND)
    m = run.metrics
    # 5 N needs a 26 deg lean on the ground, more than the land detector allows: still armed
    assert run.outcome.ok and run.outcome.landed_still_armed
    assert [s for s, _ in run.states] == ["WAITING_HEALTHY", "TRACKING", "LANDING", "DONE"]
    in_process = run_scenario(
        cfg.companion, get_scenario("paper-circle"), "sta-observer", wind_n=5.0, plant_config=cfg.plant
    )
    sim = compute_metrics(in_process, in_process.alarm_levels_n[1], True)
    baseline = fly_position_targets(cfg)
    print(
        f"\npaper-circle 5 N over MAVLink: RMSE {m['rmse_m']:.4f} m, steady {m['rmse_steady_m']:.4f} m, "
        f"max {m['max_error_m']:.3f} m, MSE x/y {m['mse_x_m2']:.5f}/{m['mse_y_m2']:.5f}, "
        f"force error {m['force_relative_error'] * 100:.2f} %, thrust scale {run.summary['thrust_scale']:.4f}\n"
        f"in-process: RMSE {sim.rmse_xy:.4f} m, steady {sim.rmse_steady:.4f} m\n"
        f"fake autopilot position targets: RMSE {baseline['rmse_m']:.4f} m, steady {baseline['rmse_steady_m']:.4f} m"
    )
    assert m["rmse_steady_m"] <= 0.02
    assert m["rmse_m"] <= 1.5 * sim.rmse_xy
    assert m["rmse_m"] < baseline["rmse_m"] and m["rmse_steady_m"] < baseline["rmse_steady_m"]
    assert m["rmse_steady_m"] < ARDUCOPTER_STEADY_RMSE_M
    assert m["force_relative_error"] <= 0.05
    # the stale MOT_THST_HOVER (0.54 reported, 0.49 true) is learned: scale ~ 0.54 / 0.49
    # on the wire: the wind estimate to the ground station at ~publish_rate_hz, state changes as STATUSTEXT
    out = [m for d, m in run.tlog() if d == "out"]
    named = [m for m in out if m.get_type() == "NAMED_VALUE_FLOAT"]
    assert {m.name for m in named} == {"WIND_FX", "WIND_FY", "WIND_ALRM"}
    fy = [(m.time_boot_ms * 1e-3, m.value) for m in named if m.name == "WIND_FY"]
    rate = (len(fy) - 1) / (fy[-1][0] - fy[0][0])
    assert rate == pytest.approx(cfg.companion.mavlink.publish_rate_hz, rel=0.1)
    t0 = run.flight.supervisor.mission_start_s
    steady_fy = [v for t, v in fy if 15.0 < t - t0 < 40.0]
    assert np.median(steady_fy) == pytest.approx(5.0, abs=0.05)
    texts = [m.text for m in out if m.get_type() == "STATUSTEXT"]
    assert [t.split(":")[0] for t in texts if t.startswith("STW ")] == [
        "STW WAITING_HEALTHY",
        "STW TRACKING",
        "STW LANDING",
        "STW DONE",
    ]
    true_hover = cfg.plant.vehicle.weight_n / cfg.plant.vehicle.max_thrust_n
    assert run.summary["thrust_scale"] == pytest.approx(cfg.plant.autopilot.mot_thst_hover / true_hover, rel=0.03)


def fly_position_targets(cfg) -> dict:
    """The user's baseline without this project: the fake ArduCopter's own position
    controller flying paper-circle by SET_POSITION_TARGET_LOCAL_NED (position, velocity and
    acceleration feed-forward) in the same wind; errors from its LOCAL_POSITION_NED."""
    wind = MissionWind(PAPER_CIRCLE_WIND)
    traj = Circle(3.0, 20.0, 40.0, origin_ned=(0.0, 0.0, -2.0))
    errors = []
    with FakeAutopilot(cfg.plant, lockstep=True, airborne=True, wind=wind) as fa:
        conn = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{fa.port}", source_system=255, source_component=190, dialect="ardupilotmega"
        )
        conn.mav.heartbeat_send(6, 8, 0, 0, 4)
        conn.mav.command_long_send(1, 1, 511, 0, 32, 20000, 0, 0, 0, 0, 0)
        t0 = None
        while True:
            msg = conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=5.0)
            assert msg is not None, "no telemetry from the fake autopilot"
            t = msg.time_boot_ms * 1e-3
            if t0 is None:
                t0 = t
                wind.start(t0)
            tm = t - t0
            if tm > traj.duration_s:
                break
            ref = traj.reference(tm)
            errors.append((tm, msg.x - ref.position_ned[0], msg.y - ref.position_ned[1]))
            nxt = traj.reference(tm + 0.02)
            # type_mask 0x800: position, velocity, acceleration and yaw used; yaw rate ignored
            conn.mav.set_position_target_local_ned_send(
                int(msg.time_boot_ms),
                1,
                1,
                1,
                0x0800,
                *nxt.position_ned,
                *nxt.velocity_ned,
                *nxt.acceleration_ned,
                0.0,
                0.0,
            )
        conn.close()
    e = np.asarray(errors)
    eh = np.hypot(e[:, 1], e[:, 2])
    return {"rmse_m": float(np.sqrt(np.mean(eh**2))), "rmse_steady_m": float(np.sqrt(np.mean(eh[e[:, 0] > 15.0] ** 2)))}


def test_wind_ramp_alarm_lands(tmp_path):
    """wind-ramp: 0 -> 8 N over 40 s; alarm within alarm.hold_s + 1 s of the true
    force crossing the level, LAND confirmed, touchdown, disarmed or reported armed."""
    cfg = e2e_config(mission={"hover": {"duration_s": 60.0}})  # the scenario: until landed or 60 s
    run = Run(tmp_path, cfg, mission="hover", profile=RampForce((0.0, 8.0, 0.0), 0.0, 40.0))
    o = run.outcome
    level = run.summary["alarm_levels_n"]["alarm"]
    assert level == pytest.approx(6.5, abs=1e-4)  # 0.631253 of LAND's m g tan(45 deg)
    crossing = run.wind.t0 + 40.0 * level / 8.0
    delay = o.alarm_time_s - crossing
    print(f"\nwind-ramp: alarm {delay:.2f} s after the true force crossed {level:.2f} N; {o.reason}")
    assert 0.0 < delay <= cfg.companion.alarm.alarm_hold_s + 1.0
    assert [s for s, _ in run.states] == ["WAITING_HEALTHY", "TRACKING", "LANDING", "DONE"]
    assert run.states[2][1].startswith("wind alarm")
    assert o.land_confirmed_time_s is not None and o.touchdown_time_s is not None
    assert o.landed_disarmed or o.landed_still_armed
    assert o.ok
    assert o.warnings == 1


def test_calm_with_noise_two_minutes_no_false_alarm(tmp_path):
    # two minutes over MAVLink, lock-step (the in-process calm scenario flies the whole ten)
    cfg = e2e_config(mission={"hover": {"duration_s": 120.0}})
    run = Run(tmp_path, cfg, mission="hover", noise=True, seed=7)
    m = run.metrics
    print(
        f"\ncalm + noise, 120 s: peak estimate {m['peak_wind_estimate_n']:.3f} N, RMSE {m['rmse_m']:.4f} m, "
        f"wall {run.summary['wall_time_s']:.1f} s, autopilot {run.autopilot.stats()}"
    )
    assert run.summary["outcome"]["transitions"][1][2] == "TRACKING"
    assert run.flight.supervisor.record.mission_time_s[-1] > 119.9
    assert run.outcome.alarm_time_s is None and run.outcome.warnings == 0
    assert m["peak_wind_estimate_n"] < 0.5 * run.summary["alarm_levels_n"]["warn"]


def test_pilot_loiter_stops_setpoints_and_mode_is_never_changed_back(tmp_path):
    cfg = e2e_config()
    gcs = {}

    def pilot(run):
        sup = run.flight.supervisor
        if sup.mission_start_s is None:
            return
        t = sup.vehicle_time_s - sup.mission_start_s
        if "conn" not in gcs:
            gcs["conn"] = mavutil.mavlink_connection(
                f"udpout:127.0.0.1:{run.autopilot.ports[1]}",
                source_system=255,
                source_component=190,
                dialect="ardupilotmega",
            )
            gcs["conn"].mav.heartbeat_send(6, 8, 0, 0, 4)
        if t > 10.0 and "loiter" not in gcs:
            gcs["loiter"] = t
            gcs["conn"].mav.command_long_send(1, 1, 176, 0, 1, 5, 0, 0, 0, 0, 0)  # pilot: LOITER
        if t > 16.0 and "land" not in gcs:
            gcs["land"] = t
            gcs["conn"].mav.command_long_send(1, 1, 176, 0, 1, 9, 0, 0, 0, 0, 0)  # pilot: LAND

    run = Run(tmp_path, cfg, mission="circle", links=2, on_cycle=pilot)
    gcs["conn"].close()
    assert [s for s, _ in run.states] == ["WAITING_HEALTHY", "TRACKING", "YIELDED", "DONE"]
    assert run.outcome.ok and run.outcome.landed_disarmed
    log = run.tlog()
    first_loiter = next(
        i for i, (d, m) in enumerate(log) if d == "in" and m.get_type() == "HEARTBEAT" and m.custom_mode == 5
    )
    after = log[first_loiter + 1 :]
    assert not [m for d, m in after if d == "out" and m.get_type() == "SET_ATTITUDE_TARGET"]
    assert not [
        m
        for d, m in after
        if d == "out" and (m.get_type() == "SET_MODE" or (m.get_type() == "COMMAND_LONG" and m.command == 176))
    ]
    before = [m for d, m in log[:first_loiter] if d == "out" and m.get_type() == "SET_ATTITUDE_TARGET"]
    assert len(before) > 400  # it was flying the circle


@pytest.mark.parametrize("cut_s,expect", [(1.0, "resume"), (5.0, "land")])
def test_link_cut(tmp_path, cut_s, expect):
    cfg = e2e_config(mission={"hover": {"duration_s": 15.0}})

    def cut(run):
        run.autopilot.faults.cut_link(run.flight.supervisor.mission_start_s + 5.0, cut_s)

    run = Run(tmp_path, cfg, mission="hover", speedup=paced(5.0), on_tracking=cut)
    o = run.outcome
    states = [s for s, _ in run.states]
    assert o.ok and o.touchdown_time_s is not None, o
    assert len(o.link_losses) == 1 and o.link_losses[0][1] == pytest.approx(cut_s, abs=0.15)
    log = run.tlog()
    sent_t = [m.time_boot_ms * 1e-3 for d, m in log if d == "out" and m.get_type() == "SET_ATTITUDE_TARGET"]
    gaps = np.diff(sent_t)
    assert gaps.max() == pytest.approx(cut_s, abs=0.15)  # nothing sent while no telemetry came
    if expect == "resume":
        assert states == ["WAITING_HEALTHY", "TRACKING", "LINK_LOST", "TRACKING", "LANDING", "DONE"]
        assert "mission complete" in run.states[4][1]
    else:
        assert states == ["WAITING_HEALTHY", "TRACKING", "LINK_LOST", "LANDING", "DONE"]
        assert "link lost for 5." in run.states[3][1]
        assert o.land_confirmed_time_s is not None


def test_guid_options_without_bit3_refuses_to_engage(tmp_path, capsys):
    from stwind_companion.cli import main

    cfg = e2e_config(autopilot={"guid_options": 0})
    with pytest.raises(
        EngageRefused, match=r"GUID_OPTIONS is 0: without bit 3 \(value 8\).*climb rate.*Fix: set GUID_OPTIONS to 8"
    ):
        Run(tmp_path / "api", cfg, connect_only=True)
    with FakeAutopilot(cfg.plant, lockstep=True, airborne=True) as fa:
        code = main(["-q", "run", "--connect", f"udpout:127.0.0.1:{fa.port}", "--log-dir", str(tmp_path / "cli")])
        assert fa.stats()["received"] > 0 and fa.firmware.rejected_targets == 0
        assert fa.handler.setpoints == 0
    err = capsys.readouterr().err
    assert code == 2 and "GUID_OPTIONS is 0" in err and "mavlink.set_guid_options: true" in err


def test_bad_telemetry_never_commands_outside_limits(tmp_path):
    cfg = e2e_config(mission={"circle": {"duration_s": 20.0}})
    nan_window = {}

    def inject(run):
        fa = run.autopilot
        t0 = run.flight.supervisor.mission_start_s
        attitude = fa.telemetry.builders[30]

        def broken_attitude():
            msg = attitude()
            if t0 + 6.0 <= fa.firmware.time_boot_s < t0 + 6.5:
                msg.roll = math.nan
                msg.pitch = math.inf
            return msg

        def install():
            fa.telemetry.builders[30] = broken_attitude
            fa.firmware.ekf.start_gps_glitch(t0 + 9.0, 0.1, (100.0, 0.0, 0.0))  # a spike: rejected
            fa.firmware.ekf.start_gps_glitch(t0 + 12.0, 1.0, (100.0, 0.0, 0.0))  # held 1 s: an EKF reset

        fa.call(install)
        nan_window["t0"] = t0

    truth = []

    def record_truth(run):
        t0 = run.flight.supervisor.mission_start_s
        if t0 is not None:
            truth.append((run.autopilot.firmware.time_boot_s - t0, *run.autopilot.plant.truth.position_ned[:2]))

    run = Run(tmp_path, cfg, mission="circle", on_tracking=inject, on_cycle=record_truth)
    rejected = run.summary["telemetry_rejected"]
    assert rejected["attitude not finite"] >= 20 and rejected["position jump"] >= 5
    limits = cfg.companion.limits
    sent = [m for d, m in run.tlog() if d == "out" and m.get_type() == "SET_ATTITUDE_TARGET"]
    assert len(sent) > 800
    for m in sent:
        assert all(math.isfinite(v) for v in (*m.q, m.thrust))
        assert quaternion_norm(m.q) == pytest.approx(1.0, abs=1e-6) and m.type_mask == 7
        roll, pitch, _ = euler_from_quaternion(m.q)
        assert math.acos(math.cos(roll) * math.cos(pitch)) <= limits.angle_max_rad + 1e-6
        assert 0.0 <= m.thrust <= 1.0
    t0 = nan_window["t0"]
    during_nan = [m for m in sent if t0 + 6.1 < m.time_boot_ms * 1e-3 < t0 + 6.5]
    assert not during_nan  # stale attitude: nothing flown
    # the vehicle itself never went anywhere: its TRUE track stayed on the circle as
    # flown (the mission joined from the vehicle at the engagement)
    circle = run.flight.supervisor.reference_trajectory
    off = [
        math.hypot(x - circle.reference(t).position_ned[0], y - circle.reference(t).position_ned[1])
        for t, x, y in truth
        if 3.0 < t < 20.0
    ]
    print(f"\nbad telemetry: rejected {dict(rejected)}; true track max {max(off):.3f} m off the circle after t = 3 s")
    assert max(off) < 0.25 and run.outcome.ok


def test_signed_link_flies_and_a_keyless_companion_is_told_why(tmp_path):
    key = bytes(range(100, 132))
    key_file = tmp_path / "signing.key"
    key_file.write_text(key.hex())
    key_file.chmod(0o600)
    cfg = e2e_config(
        autopilot={"signing_key_hex": key.hex()},
        mission={"hover": {"duration_s": 5.0}},
        mavlink={"signing_key_file": str(key_file)},
    )
    run = Run(tmp_path / "signed", cfg, mission="hover")
    assert run.outcome.ok and run.flight.vehicle.setpoints_sent > 200
    # MAVLink 2 incompat_flags bit 0 (MAVLINK_IFLAG_SIGNED), both directions
    assert all(m.get_msgbuf()[2] & 1 for _, m in run.tlog())
    unsigned = e2e_config(autopilot={"signing_key_hex": key.hex()})
    with pytest.raises(LinkError, match="signs its MAVLink 2 messages.*set mavlink.signing_key_file"):
        Run(tmp_path / "unsigned", unsigned, connect_only=True)


def test_run_command_against_a_stwind_sitl_process(tmp_path, capsys):
    """The user's path: ``stwind-sitl`` in its own process, ``stwind-companion run`` auto-engaging."""
    import json
    import subprocess
    import sys

    import yaml

    from stwind_companion.cli import main

    sitl_file, cfg_file = tmp_path / "sitl.yaml", tmp_path / "companion.yaml"
    sitl_file.write_text(yaml.safe_dump({"autopilot": {"boot": FAST_BOOT_EARLY_GPS, "guid_options": 8}}))
    cfg_file.write_text(yaml.safe_dump({"mission": {"hover": {"duration_s": 5.0}}}))
    sitl = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sitl.cli",
            "--connect",
            "udpin:127.0.0.1:0",
            "--lockstep",
            "--config",
            str(sitl_file),
            "--wind-force",
            "2",
            "--wind-dir-deg",
            "90",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        line = sitl.stdout.readline()
        assert line.startswith("stwind-sitl: ready"), line
        port = int(line.split()[-1])
        code = main(
            [
                "-q",
                "run",
                "--connect",
                f"udpout:127.0.0.1:{port}",
                "--config",
                str(cfg_file),
                "--engage",
                "auto",
                "--mission",
                "hover",
                "--log-dir",
                str(tmp_path / "logs"),
            ]
        )
    finally:
        sitl.terminate()
        sitl.wait(timeout=10)
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0, result
    assert result["outcome"] in ("landed and disarmed", "landed, still armed: disarm from the RC or ground station")
    assert result["metrics"]["cycles"] == pytest.approx(250, abs=2)
    assert result["metrics"]["peak_wind_estimate_n"] == pytest.approx(2.0, abs=0.2)
