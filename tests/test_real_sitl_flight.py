"""The companion against the real ArduCopter firmware (SITL, 3 kg "+" frame): preflight
check, the paper circle in three winds, the flight's own DataFlash log through replay,
a pilot taking over, and a wind ramp that the alarm must land before LAND loses.

The companion's config is a user's minimal profile, ``vehicle: {mass_kg: 3.0}``
(``COMPANION_3KG``): thrust limits and the wind-alarm levels follow from the mass and
the ANGLE_MAX the firmware reports.

Every figure is in vehicle time, from the companion's flight log and SITL's telemetry.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from pymavlink import mavutil
from real_sitl_harness import (
    COMPANION_3KG,
    EKF_READY_TEXT,
    GRAVITY,
    SITL_MASS_KG,
    SITL_PARAMS,
    engagement_figures,
    ground_station,
    start_companion,
    tracking_figures,
    write_config,
)
from real_sitl_watch import real_speedup

from stwind_companion.config import load_config

pytestmark = [pytest.mark.real_sitl, pytest.mark.slow]
REPO = Path(__file__).resolve().parent.parent

CIRCLE_WINDS_M_S = (0.0, 5.0, 9.2)
CIRCLE_ANGLE_MAX_CDEG = 4500
"""9.2 m/s needs 26 deg of lean on this frame (reference flights of ArduCopter's own
position controller), 85 % of LAND's capacity at the stock 30 deg: a user flying in it
raises ANGLE_MAX, and the capacity-relative alarm follows (63 % of 29.4 N: 18.6 N)."""


def capacity_n(angle_max_cdeg: float) -> float:
    """The wind force LAND can hold: m g tan(ANGLE_MAX)."""
    return SITL_MASS_KG * GRAVITY * math.tan(math.radians(angle_max_cdeg / 100.0))


def alarm_level_n(config_path, angle_max_cdeg: float) -> float:
    """The alarm level the companion sets on connect from the firmware's ANGLE_MAX."""
    from stwind_companion.config import load_config

    return load_config(config_path).alarm.levels_n(SITL_MASS_KG, math.radians(angle_max_cdeg / 100.0))[1]


@pytest.fixture(scope="module")
def circle_flights(arducopter_binary, real_sitl_netns, tmp_path_factory):
    """One ``run --engage auto --mission circle`` per wind, flown once for the module."""
    from sitl.ardupilot import ArduCopterSitl

    flights = {}

    def fly(wind: float, gains: dict | None = None):
        key = (wind, json.dumps(gains, sort_keys=True))
        if key not in flights:
            work = tmp_path_factory.mktemp(f"circle-{wind:g}")
            params = {**SITL_PARAMS, "SIM_WIND_SPD": wind, "ANGLE_MAX": CIRCLE_ANGLE_MAX_CDEG}
            sitl = ArduCopterSitl(arducopter_binary, work / "sitl", params, speedup=real_speedup())
            with sitl:
                config = write_config(work, COMPANION_3KG, gains or {})
                run = start_companion(
                    work, sitl.url(0), config, "--engage", "auto", "--mission", "circle", speedup=real_speedup()
                )
                try:
                    run.wait(timeout_s=400.0 / real_speedup() + 60.0)
                finally:
                    run.kill()
            flights[key] = (run, sitl)
        return flights[key]

    return fly


@pytest.mark.parametrize("wind", CIRCLE_WINDS_M_S)
def test_circle_in_wind(circle_flights, wind):
    """Steady RMSE <= 2 cm, MSE <= 0.003 m^2 per axis, and the wind-force estimate within
    3 % of the force the mean tilt balances (m g tan(tilt) over whole circle periods)."""
    run, _ = circle_flights(wind)
    assert run.returncode == 0, run.output[-3000:]
    # at 9.2 m/s the firmware's land detector does not fire (it needs a small lean):
    # the companion reports the vehicle on the ground, still armed
    assert run.summary["outcome"].startswith("landed"), run.summary
    fig = tracking_figures(run.cycles(), SITL_MASS_KG)
    assert fig.rmse_steady_m <= 0.02, fig
    assert fig.mse_x_m2 <= 0.003 and fig.mse_y_m2 <= 0.003, fig
    if wind > 0.0:
        assert fig.mean_wind_estimate_n == pytest.approx(fig.tilt_balance_force_n, rel=0.03), fig
    else:
        assert fig.mean_wind_estimate_n <= 0.03 * SITL_MASS_KG * GRAVITY, fig  # below 3 % of the weight


def test_tuned_gains_fly_the_real_firmware(circle_flights, tmp_path):
    """The gains ``tune`` found for this frame on the in-process simulator
    (config/gains/sitl-plus-3kg.yaml) fly the real firmware's 5 m/s circle no worse than
    the defaults: steady RMSE within 10 % of theirs (flight-to-flight scatter is ~3 %),
    every thrust command at least 1 N inside the limits."""
    gains = yaml.safe_load((REPO / "config" / "gains" / "sitl-plus-3kg.yaml").read_text())
    tuned, _ = circle_flights(5.0, {"controller": gains["controller"]})
    default, _ = circle_flights(5.0)
    assert tuned.returncode == 0 and tuned.summary["outcome"].startswith("landed"), tuned.output[-3000:]
    fig_tuned = tracking_figures(tuned.cycles(), SITL_MASS_KG)
    fig_default = tracking_figures(default.cycles(), SITL_MASS_KG)
    assert fig_tuned.rmse_steady_m <= 1.10 * fig_default.rmse_steady_m, (fig_tuned, fig_default)
    limits = load_config(write_config(tmp_path, COMPANION_3KG, {"controller": gains["controller"]})).limits
    c = tuned.cycles()
    thrust = c["cmd_thrust_n"][c["state"] == "TRACKING"]
    assert thrust.size and limits.thrust_min_n + 1.0 < thrust.min() and thrust.max() < limits.thrust_max_n - 1.0, (
        thrust.min(),
        thrust.max(),
    )


@pytest.mark.parametrize("wind", CIRCLE_WINDS_M_S)
def test_engagement_after_takeoff_is_bumpless(circle_flights, wind):
    """The switch from the firmware's take-off to the companion: in the first 5 s of
    tracking the commanded tilt stays within 5 deg of what the steady circle needs and the
    thrust within 0.8-1.2 of the weight; the largest tracking error of the flight <= 10 cm."""
    run, _ = circle_flights(wind)
    eng = engagement_figures(run.cycles(), SITL_MASS_KG)
    assert eng.max_tilt_deg <= eng.steady_max_tilt_deg + 5.0, eng
    assert 0.8 <= eng.thrust_min_weight and eng.thrust_max_weight <= 1.2, eng
    assert eng.max_error_m <= 0.10, eng


def test_dataflash_log_replays_to_the_live_estimate(circle_flights, tmp_path):
    """The firmware's own log of the 5 m/s flight through ``replay``: over the steady
    circle the mean wind estimate is within 2 % of the companion's live one."""
    run, sitl = circle_flights(5.0)
    logs = sitl.dataflash_logs()
    assert logs, "SITL wrote no DataFlash log"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "stwind_companion.cli",
            "-q",
            "replay",
            str(logs[-1]),
            "--mass-kg",
            str(SITL_MASS_KG),
            "--out",
            str(tmp_path),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    summary = json.loads(done.stdout)
    replayed = np.genfromtxt(summary["csv"], delimiter=",", names=True)
    c = run.cycles()
    tracking = c["state"] == "TRACKING"
    t = c["time_s"][tracking]
    window = (t[0] + 15.0, t[0] + 35.0)  # one whole circle period in the steady part
    live = t >= window[0]
    live &= t < window[1]
    live_force = math.hypot(np.mean(c["wind_fx_n"][tracking][live]), np.mean(c["wind_fy_n"][tracking][live]))
    in_window = (replayed["time_s"] >= window[0]) & (replayed["time_s"] < window[1])
    assert in_window.sum() > 500
    replay_force = math.hypot(np.mean(replayed["fx_n"][in_window]), np.mean(replayed["fy_n"][in_window]))
    assert replay_force == pytest.approx(live_force, rel=0.02), (replay_force, live_force)


def test_check_against_the_real_firmware(real_sitl, tmp_path):
    """GUID_OPTIONS 0 gives FAIL with the fix; 8 with a healthy EKF gives PASS with only the
    mass configured; an alarm level LAND cannot hold at the firmware's ANGLE_MAX FAILs."""
    sitl = real_sitl({**SITL_PARAMS, "GUID_OPTIONS": 0})
    gcs = ground_station(sitl, serial=0)  # starts SITL's clock
    assert (
        gcs.recv("STATUSTEXT", timeout_s=120.0 / real_speedup() + 30.0, condition=lambda m: EKF_READY_TEXT in m.text)
        is not None
    ), gcs.texts
    config = write_config(tmp_path, COMPANION_3KG, {"logging": {"log_dir": str(tmp_path / "logs")}})

    def check(config=config):
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "stwind_companion.cli",
                "-q",
                "check",
                "--connect",
                sitl.url(1),
                "--config",
                str(config),
                "--time-scale",
                f"{real_speedup():g}",
                "--json",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        report = json.loads(done.stdout)
        return done.returncode, {i["name"]: i for i in report["items"]}

    code, items = check()
    assert code != 0
    assert items["GUID_OPTIONS"]["status"] == "FAIL"
    assert "GUID_OPTIONS" in items["GUID_OPTIONS"]["fix"] and "8" in items["GUID_OPTIONS"]["fix"]
    assert items["EKF"]["status"] == "PASS"
    assert gcs.set_param("GUID_OPTIONS", 8) == 8.0
    code, items = check()
    failed = {n: i for n, i in items.items() if i["status"] == "FAIL"}
    assert code == 0 and not failed, failed
    assert items["GUID_OPTIONS"]["status"] == "PASS" and items["ANGLE_MAX"]["status"] == "PASS"
    assert (
        items["ANGLE_MAX"]["detail"].startswith("30 deg: LAND holds 17.0 N")
        and "wind alarm at 10.72 N" in items["ANGLE_MAX"]["detail"]
    )
    profile = items["vehicle profile"]
    assert profile["status"] == "PASS" and "MOT_SPIN_MIN 0.15" in profile["detail"], profile
    assert "MOT_THST_HOVER 0.39" in profile["detail"] and "implies thrust-to-weight 2.56" in profile["detail"], profile
    # a fixed alarm level at a lowered ANGLE_MAX: LAND holds 7.9 N at 15 deg, not the 13 N
    (tmp_path / "fixed").mkdir()
    fixed = write_config(
        tmp_path / "fixed",
        COMPANION_3KG,
        {"logging": {"log_dir": str(tmp_path / "logs")}, "alarm": {"warn_force_n": 11.0, "alarm_force_n": 13.0}},
    )
    assert gcs.set_param("ANGLE_MAX", 1500) == 1500.0
    code, items = check(fixed)
    assert code != 0 and items["ANGLE_MAX"]["status"] == "FAIL", items["ANGLE_MAX"]
    assert items["ANGLE_MAX"]["detail"].startswith("15 deg: LAND holds 7.9 N"), items["ANGLE_MAX"]
    assert (
        "raise ANGLE_MAX to 31 deg" in items["ANGLE_MAX"]["fix"]
        and "alarm.alarm_force_n to 5.9 N" in items["ANGLE_MAX"]["fix"]
    )
    code, items = check()  # the capacity-relative default follows it
    assert code == 0 and items["ANGLE_MAX"]["status"] == "PASS", items["ANGLE_MAX"]


def _fly_with_ground_station(
    real_sitl, tmp_path, params: dict, config_layers: tuple, mission: str, pilot, timeout_vehicle_s: float = 300.0
):
    """Start SITL and the companion (SERIAL0), then call ``pilot(gcs, t)`` with a ground
    station on SERIAL1 on every GLOBAL_POSITION_INT (t in vehicle seconds) until the
    companion exits."""
    sitl = real_sitl(params)
    config = write_config(tmp_path, COMPANION_3KG, *config_layers)
    run = start_companion(
        tmp_path, sitl.url(0), config, "--engage", "auto", "--mission", mission, speedup=real_speedup()
    )
    try:
        gcs = ground_station(sitl, serial=1)
        gcs.set_rate(mavutil.mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10.0)
        while run.process.poll() is None:
            msg = gcs.recv("GLOBAL_POSITION_INT", timeout_s=5.0)
            if msg is None:
                gcs.set_rate(mavutil.mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10.0)
                continue
            t = msg.time_boot_ms / 1000.0
            assert t < timeout_vehicle_s, "flight did not end"
            pilot(gcs, t, msg)
        run.wait(timeout_s=30.0)
    finally:
        run.kill()
    return run, gcs


def test_pilot_takes_over_with_loiter(real_sitl, tmp_path):
    """LOITER from a second link mid-circle: no setpoint after the HEARTBEAT that shows
    it, and no mode command from the companion ever after (the pilot then lands)."""
    marks: dict = {}

    def pilot(gcs, t, msg):
        hb = gcs.last.get("HEARTBEAT")
        if "airborne" not in marks and msg.relative_alt > 1800 and hb is not None and hb.custom_mode == 4:
            marks["airborne"] = t
        if "airborne" in marks and "loiter" not in marks and t > marks["airborne"] + 12.0:
            marks["loiter"] = t
            assert gcs.set_mode(5) == mavutil.mavlink.MAV_RESULT_ACCEPTED
        if "loiter" in marks and "land" not in marks and t > marks["loiter"] + 6.0:
            marks["land"] = t
            assert gcs.set_mode(9) == mavutil.mavlink.MAV_RESULT_ACCEPTED

    run, _ = _fly_with_ground_station(real_sitl, tmp_path, {**SITL_PARAMS, "SIM_WIND_SPD": 5.0}, (), "circle", pilot)
    assert "land" in marks, marks
    assert run.returncode == 0, run.output[-3000:]
    log = run.tlog()
    first_loiter = next(
        i
        for i, (d, m) in enumerate(log)
        if d == "in" and m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1 and m.custom_mode == 5
    )
    before = [m for d, m in log[:first_loiter] if d == "out" and m.get_type() == "SET_ATTITUDE_TARGET"]
    after = [m for d, m in log[first_loiter + 1 :] if d == "out"]
    assert len(before) > 400  # it was flying the circle (50 Hz for > 8 s)
    assert not [m for m in after if m.get_type() == "SET_ATTITUDE_TARGET"]
    assert not [m for m in after if m.get_type() == "SET_MODE" or (m.get_type() == "COMMAND_LONG" and m.command == 176)]
    states = [e["text"].split(":")[0] for e in run.events() if e["kind"] == "state"]
    assert any(s.endswith("-> YIELDED") for s in states), states


def test_wind_ramp_alarm_lands_before_land_is_overpowered(real_sitl, tmp_path):
    """SIM_WIND_SPD raised in flight over SERIAL1 (6 -> 12 m/s at 0.1 m/s per second):
    warning, then the alarm within alarm_hold_s + 1 s of the estimate crossing the level,
    LAND confirmed, touchdown reported, and all of it while the wind force stays below
    what LAND holds at the stock ANGLE_MAX, m g tan(30 deg) = 17 N."""
    angle_max = 3000
    ramp: dict = {}

    def pilot(gcs, t, msg):
        if "start" not in ramp and msg.relative_alt > 1800:
            ramp["start"], ramp["speed"] = t + 5.0, 6.0
        if "start" in ramp and t >= ramp["start"] and ramp["speed"] < 12.0:
            speed = min(12.0, 6.0 + 0.1 * (t - ramp["start"]))
            if speed >= ramp["speed"] + 0.1:
                ramp["speed"] = speed
                gcs.mav.param_set_send(1, 1, b"SIM_WIND_SPD", speed, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
                ramp.setdefault("history", []).append((t, speed))

    run, _ = _fly_with_ground_station(
        real_sitl,
        tmp_path,
        {**SITL_PARAMS, "SIM_WIND_SPD": 6.0, "ANGLE_MAX": angle_max},
        ({"mission": {"hover": {"duration_s": 200.0}}},),
        "hover",
        pilot,
    )
    level = alarm_level_n(tmp_path / "companion.yaml", angle_max)
    assert level == pytest.approx(0.631253 * capacity_n(angle_max))  # 10.7 N, from the mass alone
    c = run.cycles()
    events = run.events()
    texts = [(float(e["time_s"]), e["text"]) for e in events if e["time_s"]]
    warn_t = next(t for t, x in texts if x.startswith("Wind warning"))
    alarm_t = next(t for t, x in texts if x.startswith("WIND ALARM"))
    land_t = next(t for t, x in texts if x == "LAND confirmed by HEARTBEAT")
    touchdown_t = next(t for t, x in texts if x.startswith("touchdown at"))
    assert warn_t < alarm_t <= land_t < touchdown_t
    above = c["wind_n"] > level
    t = c["time_s"]
    # the start of the last uninterrupted run above the level before the alarm
    idx = np.flatnonzero(~above & (t < alarm_t))
    crossing_t = t[idx[-1] + 1]
    assert 0.9 <= alarm_t - crossing_t <= 1.0 + 1.0, (crossing_t, alarm_t)
    until_touchdown = t <= touchdown_t
    assert np.nanmax(c["wind_n"][until_touchdown]) < capacity_n(angle_max), np.nanmax(c["wind_n"][until_touchdown])
    # LAND held the vehicle: it came down within 1.5 m of where the alarm fired
    at_alarm = np.flatnonzero(t >= alarm_t)[0]
    at_touchdown = np.flatnonzero(t >= touchdown_t)[0]
    drift = math.hypot(c["x_m"][at_touchdown] - c["x_m"][at_alarm], c["y_m"][at_touchdown] - c["y_m"][at_alarm])
    assert drift < 1.5, drift
    assert run.returncode == 0, run.output[-3000:]
