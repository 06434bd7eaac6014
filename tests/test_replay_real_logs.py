"""Replay of real ArduCopter SITL flights: calm and a 5 m/s wind from the west.

The real-firmware logs (tests/data/arducopter-sitl, README there) are of a 3 kg vehicle; its
steady wind force during the position hold is m g tan(tilt) to a few per cent.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from stwind_companion.alarm import AlarmLevel
from stwind_companion.config import load_config, replace_in
from stwind_companion.frames import GRAVITY_M_S2, tilt_angle, wind_from_direction_to_force_direction
from stwind_companion.replay import read_log, replay_flight, replay_log
from stwind_companion.replay.summary import summarize

DATA = Path(__file__).resolve().parent / "data" / "arducopter-sitl"  # README there
MASS_KG = 3.0
CONFIG = load_config()


def hold_window(flight: str) -> tuple[float, float]:
    """The steady part of the position hold, in vehicle boot time (flight.json)."""
    info = json.loads((DATA / flight / "flight.json").read_text())
    start = info["phases"]["hold"]["boot_s"][0]
    a, b = info["hold"]["window_s"]
    return start + a, start + b


@pytest.fixture(scope="module")
def replays():
    return {
        (f, kind): replay_log(DATA / f / name, CONFIG, MASS_KG)
        for f in ("calm", "w5")
        for kind, name in (("bin", "00000001.BIN"), ("tlog", "flight.tlog"))
    }


def hold_mean(result, flight):
    t0, t1 = hold_window(flight)
    sel = (result.time_s >= t0) & (result.time_s <= t1) & result.valid
    assert sel.sum() > 200  # ~5 s at 50 Hz
    tilt = np.mean([tilt_angle(r, p) for r, p, _ in result.attitude_rad[sel]])
    return result.accel_m_s2[sel].mean(axis=0), tilt, sel


@pytest.mark.parametrize("kind", ["bin", "tlog"])
def test_hold_in_wind_matches_g_tan_tilt_and_points_downwind(replays, kind):
    result = replays[("w5", kind)]
    accel, tilt, _ = hold_mean(result, "w5")
    expected = GRAVITY_M_S2 * math.tan(tilt)
    assert math.degrees(tilt) == pytest.approx(11.6, abs=0.2)  # the README's hold tilt
    assert np.hypot(*accel) == pytest.approx(expected, rel=0.10)
    assert np.hypot(*accel) == pytest.approx(expected, rel=0.02)  # measured: within 0.3 %
    # SIM_WIND_DIR is where the wind comes FROM (270 = west): it pushes east
    downwind = wind_from_direction_to_force_direction(result.flight.params["SIM_WIND_DIR"])
    angle = math.degrees(math.acos(np.dot(accel, downwind) / np.hypot(*accel)))
    assert result.flight.params["SIM_WIND_DIR"] == 270.0 and angle < 3.0


@pytest.mark.parametrize("kind", ["bin", "tlog"])
def test_calm_air_stays_below_five_hundredths_of_g(replays, kind):
    result = replays[("calm", kind)]
    accel, _, _ = hold_mean(result, "calm")
    assert np.hypot(*accel) < 0.01 * GRAVITY_M_S2
    flying = result.flying & result.valid
    assert flying.sum() / result.rate_hz > 55.0  # the whole flight, take-off to touchdown
    assert np.nanmax(result.force_magnitude_n[flying]) / MASS_KG < 0.05 * GRAVITY_M_S2


@pytest.mark.parametrize("flight", ["calm", "w5"])
def test_bin_and_tlog_of_one_flight_agree(replays, flight):
    rb, rt = replays[(flight, "bin")], replays[(flight, "tlog")]
    ab, _, _ = hold_mean(rb, flight)
    at, _, _ = hold_mean(rt, flight)
    assert np.hypot(*(ab - at)) <= 0.10 * max(np.hypot(*ab), 0.05)
    # and through the 40 s circle (the force swings with the airspeed), sample by sample
    info = json.loads((DATA / flight / "flight.json").read_text())
    c0, c1 = info["phases"]["circle"]["boot_s"]
    t = np.arange(c0 + 5.0, c1, 0.02)
    fb = np.column_stack([np.interp(t, rb.time_s, rb.force_n[:, i]) for i in (0, 1)])
    ft = np.column_stack([np.interp(t, rt.time_s, rt.force_n[:, i]) for i in (0, 1)])
    rms_diff = np.sqrt(np.mean(np.sum((fb - ft) ** 2, axis=1)))
    assert rms_diff < 0.10 * max(np.hypot(*fb.T).mean(), 0.5)


@pytest.mark.parametrize("source", ["servo_output_raw", "vfr_hud"])
def test_ground_station_thrust_sources_agree_with_the_dataflash_log(replays, source):
    config = replace_in(CONFIG, "replay.tlog_thrust_source", source)
    result = replay_log(DATA / "w5" / "flight.tlog", config, MASS_KG)
    assert result.flight.sources["thrust"].startswith(source.upper())
    accel, _, _ = hold_mean(result, "w5")
    reference, _, _ = hold_mean(replays[("w5", "bin")], "w5")
    assert np.hypot(*accel) == pytest.approx(np.hypot(*reference), rel=0.05)
    if source == "servo_output_raw":  # those tlogs carry no motor parameters
        assert any("MOT_THST_EXPO not in the log" in w for w in result.warnings)


def test_learned_thrust_scale_is_the_vertical_balance_and_fixes_the_stale_hover(replays):
    result = replays[("w5", "bin")]
    _, tilt, sel = hold_mean(result, "w5")
    assert result.flight.hover_throttle == pytest.approx(0.39, abs=1e-6)  # the stale value
    # in a steady hold T cos(tilt) = m g, so k = 1 / (ratio cos(tilt))
    ratio = result.thrust_n[sel] / result.thrust_scale[sel] / (MASS_KG * GRAVITY_M_S2)
    k_balance = 1.0 / (np.mean(ratio) * math.cos(tilt))
    assert np.mean(result.thrust_scale[sel]) == pytest.approx(k_balance, rel=0.01)
    assert 1.05 < k_balance < 1.10
    # without it the estimate reads the stale hover's error (0.367 / 0.39)
    raw = replay_log(DATA / "w5" / "00000001.BIN", replace_in(CONFIG, "replay.learn_thrust_scale", False), MASS_KG)
    accel_raw, _, _ = hold_mean(raw, "w5")
    accel, _, _ = hold_mean(result, "w5")
    assert np.hypot(*accel_raw) / np.hypot(*accel) == pytest.approx(1.0 / k_balance, rel=0.01)


def test_phases_modes_and_flying_follow_the_autopilot(replays):
    result = replays[("w5", "bin")]
    summary = summarize(result)
    names = [(p["mode"], p["flying"]) for p in summary["phases"]]
    assert names == [("GUIDED", False), ("GUIDED", True), ("LAND", True), ("LAND", False)]
    land = summary["phases"][2]
    assert land["start_s"] == pytest.approx(108.737, abs=0.03)  # MODE message of the log
    assert summary["mode_changes"] == [{"time_s": 52.278, "mode": "GUIDED"}, {"time_s": 108.737, "mode": "LAND"}]
    guided = summary["phases"][1]
    assert 5.0 < guided["mean_force_n"] < 7.0 and guided["peak_force_n"] > guided["mean_force_n"]
    assert guided["mean_force_points_to_deg"] == pytest.approx(90.0, abs=3.0)  # east
    # take-off: EV 28 (NOT_LANDED) at 55.554 s; touchdown: the simulator's "SIM Hit ground"
    # at 113.218 s, seen from the thrust 1.6 s before the land detector's EV 18 (114.807 s)
    assert guided["start_s"] == pytest.approx(55.554, abs=0.03)
    assert 113.2 < land["end_s"] < 114.2
    assert summary["flight_time_s"] == pytest.approx(land["end_s"] - guided["start_s"], abs=0.05)
    # the 3 kg vehicle against its 30 deg capacity: 5 m/s of wind is far from any alarm
    assert summary["thresholds"]["capacity_n"] == pytest.approx(
        MASS_KG * GRAVITY_M_S2 * math.tan(math.radians(30)), rel=1e-6
    )
    assert summary["warning"]["fired_at_s"] == [] and summary["alarm"]["fired_at_s"] == []


def test_unscaled_thresholds_fire_warning_in_the_hold_and_alarm_in_the_circle(replays):
    """With the 1.05 kg vehicle's newtons (5.5 / 6.5 N) on a 3 kg vehicle, the 6 N hold
    warns and the circle's downwind peaks (7.8 N) alarm: the reason for threshold_scaling."""
    config = load_config(
        overrides={"replay": {"threshold_scaling": "none"}, "alarm": {"warn_force_n": 5.5, "alarm_force_n": 6.5}}
    )
    result = replay_flight(read_log(DATA / "w5" / "00000001.BIN", config), config, MASS_KG, "test")
    th = result.thresholds
    assert (th.warn_force_n, th.alarm_force_n) == (5.5, 6.5)
    levels = [(e.level, e.time_s) for e in result.events]
    # hold, then one warning episode per downwind half of each circle lap (the force
    # drops below the 90 % hysteresis upwind), the alarm in the first one
    assert [lv for lv, _ in levels] == [AlarmLevel.WARNING, AlarmLevel.WARNING, AlarmLevel.ALARM, AlarmLevel.WARNING]
    mag = result.force_magnitude_n
    for level, threshold, hold in (
        (AlarmLevel.WARNING, th.warn_force_n, th.warn_hold_s),
        (AlarmLevel.ALARM, th.alarm_force_n, th.alarm_hold_s),
    ):
        t_fired = next(t for lv, t in levels if lv is level)
        above = (mag > threshold) & result.flying
        # first sample after which the force has stayed above the level for the hold time
        k = next(i for i in range(len(mag)) if above[i : i + int(round(hold * result.rate_hz)) + 1].all())
        assert t_fired == pytest.approx(result.time_s[k] + hold, abs=1.5 / result.rate_hz)
    assert 56.0 < levels[0][1] < 62.0 and 70.0 < levels[2][1] < 90.0
    after = (result.time_s > levels[2][1]) & result.flying
    assert np.all(result.alarm_level[after] == AlarmLevel.ALARM)  # latched until touchdown
