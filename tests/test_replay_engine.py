"""Replay engine, resampling, motor model, thresholds and outputs, on synthetic
flights with a known force and on a real SITL log (tests/data) for the command line."""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from stwind_companion.cli import main as cli_main
from stwind_companion.config import load_config, replace_in
from stwind_companion.frames import GRAVITY_M_S2, bearing_deg, thrust_axis_ned, wind_from_direction_to_force_direction
from stwind_companion.replay import FlightLog, replay_flight
from stwind_companion.replay.engine import alarm_thresholds
from stwind_companion.replay.motors import MotorCurve, vfr_hud_throttle_out
from stwind_companion.replay.output import CSV_COLUMNS, format_text, output_stem, plot, write_csv
from stwind_companion.replay.series import Channel, StepSignal, clean_samples, resample
from stwind_companion.replay.summary import summarize

CONFIG = load_config()
DATA = Path(__file__).resolve().parent / "data" / "arducopter-sitl"  # README there
MASS = 1.5


def true_force(t):
    """A steady 2 N east with a swinging north part and a gust ramped in at 20-24 s."""
    gust = 1.5 * min(1.0, max(0.0, (t - 20.0) / 4.0))
    return np.array([0.8 * math.sin(0.3 * t), 2.0 + gust])


def synthetic_flight(t_end=40.0, gap=None, seed=0) -> FlightLog:
    """A point mass flying a wobbling attitude at constant height in a known force,
    sampled like a DataFlash log: velocity and thrust at ~10 Hz, attitude at ~25 Hz,
    each with +-10 ms jitter in its time stamps."""
    rng = np.random.default_rng(seed)
    dt = 1e-3
    t = np.arange(0.0, t_end + dt, dt)
    roll, pitch, yaw = 0.15 * np.sin(0.7 * t), 0.1 * np.cos(0.5 * t), 0.3 * t
    ratio = 1.0 / (np.cos(roll) * np.cos(pitch))  # T / (m g) that holds the height
    axis = np.array([thrust_axis_ned(r, p, y) for r, p, y in zip(roll, pitch, yaw)])
    accel = -GRAVITY_M_S2 * ratio[:, None] * axis[:, :2] + np.array([true_force(x) for x in t]) / MASS
    vel = np.vstack([[0.0, 0.0], np.cumsum(0.5 * (accel[1:] + accel[:-1]) * dt, axis=0)])

    def stamps(rate):
        s = np.arange(0.05, t_end - 0.05, 1.0 / rate)
        s = np.sort(s + rng.uniform(-0.01, 0.01, s.size))
        return s if gap is None else s[(s < gap[0]) | (s > gap[1])]

    tv, ta, tt = stamps(10.0), stamps(25.0), stamps(10.0)
    velocity = np.column_stack([np.interp(tv, t, vel[:, 0]), np.interp(tv, t, vel[:, 1]), np.zeros_like(tv)])
    attitude = np.column_stack([np.interp(ta, t, c) for c in (roll, pitch, yaw)])
    return FlightLog(
        path=Path("synthetic.BIN"),
        format="synthetic",
        velocity=Channel(tv, velocity, "synthetic velocity"),
        attitude=Channel(ta, attitude, "synthetic attitude"),
        thrust_ratio=Channel(tt, np.interp(tt, t, ratio)[:, None], "synthetic thrust"),
        mode=StepSignal([0.0], ["GUIDED"], "UNKNOWN"),
        armed=StepSignal([], [], True),
        flying=StepSignal([], [], True),
        params={},
        hover_throttle=0.4,
    )


def test_known_force_is_recovered_from_irregular_samples():
    result = replay_flight(synthetic_flight(), CONFIG, MASS, "test")
    truth = np.array([true_force(t) for t in result.time_s])
    converged = result.time_s > 3.0
    err = np.hypot(*(result.force_n[converged] - truth[converged]).T)
    rms = math.sqrt(np.mean(err**2))
    assert rms < 0.05 * np.hypot(*truth[converged].T).mean()  # < 5 % of the wind
    assert rms < 0.03  # N; measured ~0.01
    assert np.allclose(result.accel_m_s2, result.force_n / MASS, equal_nan=True)
    assert result.thrust_scale[-1] == pytest.approx(1.0, abs=0.01)  # thrust right: nothing to learn
    # the observer runs at the configured fixed step, whatever the log's rates
    assert np.allclose(np.diff(result.time_s), 1.0 / CONFIG.replay.rate_hz)


def test_gap_in_the_log_invalidates_and_restarts_the_observer():
    result = replay_flight(synthetic_flight(gap=(15.0, 17.0)), CONFIG, MASS, "test")
    in_gap = (result.time_s > 15.2) & (result.time_s < 16.8)
    assert not result.valid[in_gap].any() and np.isnan(result.force_n[in_gap]).all()
    first = np.nonzero(result.valid & (result.time_s > 15.0))[0][0]
    assert 16.9 < result.time_s[first] < 17.3
    assert result.force_n[first].tolist() == [0.0, 0.0]  # the observer restarted from rest
    later = result.time_s > 20.0
    truth = np.array([true_force(t) for t in result.time_s[later]])
    assert np.sqrt(np.mean(np.sum((result.force_n[later] - truth) ** 2, axis=1))) < 0.05


def test_clean_samples_drops_corrupt_times_and_values():
    t = [0.0, 0.1, 0.2, 99.0, 0.3, 0.25, 0.4, math.nan, 0.5, 0.6]
    v = [[1.0], [1.0], [1.0], [1.0], [1.0], [1.0], [1e9], [1.0], [1.0], [1.0]]
    kept_t, kept_v, dropped = clean_samples(t, v, -10.0, 10.0, max_jump_s=0.5)
    assert kept_t.tolist() == [0.0, 0.1, 0.2, 0.3, 0.5, 0.6] and dropped == 4
    # a real pause (the next stamps continue after it) is kept
    kept_t, _, dropped = clean_samples([0.0, 0.1, 5.0, 5.1], [[0]] * 4, -1, 1, max_jump_s=0.5)
    assert kept_t.tolist() == [0.0, 0.1, 5.0, 5.1] and dropped == 0


def test_resample_interpolates_unwraps_and_flags_gaps():
    ch = Channel(np.array([0.0, 1.0, 2.0, 4.0]), np.array([[0.0, 3.0], [1.0, -3.0], [2.0, 3.0], [4.0, 3.0]]), "x")
    grid = np.array([0.5, 1.0, 1.5, 3.0, 4.5])
    values, valid = resample(ch, grid, max_gap_s=1.5, unwrap_columns=(1,))
    assert values[:, 0].tolist()[:4] == [0.5, 1.0, 1.5, 3.0]
    # +3 rad -> -3 rad is a 0.28 rad step through pi, not 6 rad backwards
    assert values[0, 1] == pytest.approx(3.0 + (2 * math.pi - 6.0) / 2)
    assert valid.tolist() == [True, True, True, False, False]  # 2->4 s is a 2 s hole; 4.5 is past the end


def test_step_signal():
    s = StepSignal([1.0, 2.0, 3.0], ["A", "A", "B"], "U")
    assert s.at(np.array([0.5, 1.0, 2.5, 3.5])) == ["U", "A", "A", "B"]
    assert s.changes() == [(1.0, "A"), (3.0, "B")]


def ardupilot_actuator(thrust, expo, spin_min, spin_max):
    """Thrust_Linearization::thrust_to_actuator with lift_max = 1, no battery scaling."""
    ratio = ((expo - 1.0) + math.sqrt((1.0 - expo) ** 2 + 4.0 * expo * thrust)) / (2.0 * expo)
    return spin_min + (spin_max - spin_min) * ratio


@pytest.mark.parametrize("thrust", [0.0, 0.1, 0.367, 0.39, 0.8, 1.0])
def test_pwm_to_thrust_inverts_ardupilots_mixer(thrust):
    curve = MotorCurve(0.65, 0.15, 0.95, 1000.0, 2000.0)
    pwm = 1000.0 + 1000.0 * ardupilot_actuator(thrust, 0.65, 0.15, 0.95)
    assert curve.thrust_from_pwm(np.array([pwm]))[0] == pytest.approx(thrust, abs=1e-9)
    assert curve.thrust_from_pwm(np.array([1100.0]))[0] == 0.0  # below MOT_SPIN_MIN: no thrust
    with pytest.raises(ValueError):
        MotorCurve(0.65, 0.5, 0.4, 1000.0, 2000.0)


def test_bearing_of_a_force():
    assert [bearing_deg(*v) for v in ((1, 0), (0, 1), (-1, 0), (0, -1))] == [0.0, 90.0, 180.0, 270.0]
    for from_deg in (0.0, 45.0, 270.0):  # a wind FROM d pushes toward d + 180
        assert bearing_deg(*wind_from_direction_to_force_direction(from_deg)) == pytest.approx(
            (from_deg + 180.0) % 360.0
        )


def test_vfr_hud_throttle_undoes_the_truncation():
    assert vfr_hud_throttle_out(np.array([36, 37])).tolist() == [0.365, 0.375]


def test_alarm_thresholds_scaling():
    def scaled(mode, params):
        cfg = replace_in(CONFIG, "replay.threshold_scaling", mode)
        return alarm_thresholds(cfg, 3.0, params, [])

    a = CONFIG.alarm
    warn, alarm = a.levels_n(CONFIG.vehicle.mass_kg, math.radians(30.0))  # the config's vehicle at the default 30 deg
    none = scaled("none", {})
    assert (none.warn_force_n, none.alarm_force_n, none.factor) == (warn, alarm, 1.0)
    mass = scaled("mass", {})
    assert mass.alarm_force_n / 3.0 == pytest.approx(alarm / CONFIG.vehicle.mass_kg)
    cap = scaled("capacity", {"ANGLE_MAX": 3000.0})
    assert cap.capacity_n == pytest.approx(3.0 * GRAVITY_M_S2 * math.tan(math.radians(30.0)))
    assert cap.alarm_force_n / cap.capacity_n == pytest.approx(a.alarm_fraction)
    assert scaled("capacity", {"ATC_ANGLE_MAX": 45.0}).angle_max_deg == pytest.approx(45.0)
    # fixed levels in N: fractions of the config's vehicle at its own tilt limit
    fixed = replace_in(replace_in(CONFIG, "alarm.warn_force_n", 5.5), "alarm.alarm_force_n", 6.5)
    fixed_cap = alarm_thresholds(
        replace_in(fixed, "replay.threshold_scaling", "capacity"), 3.0, {"ANGLE_MAX": 3000.0}, []
    )
    own_capacity = CONFIG.vehicle.weight_n * math.tan(CONFIG.limits.angle_max_rad)
    assert fixed_cap.alarm_force_n / fixed_cap.capacity_n == pytest.approx(6.5 / own_capacity)
    assert alarm_thresholds(replace_in(fixed, "replay.threshold_scaling", "none"), 3.0, {}, []).alarm_force_n == 6.5


@pytest.fixture(scope="module")
def synthetic_result():
    # the paper vehicle's levels in N (5.5 / 6.5 N), whatever the log's ANGLE_MAX
    cfg = load_config(
        overrides={"replay": {"threshold_scaling": "none"}, "alarm": {"warn_force_n": 5.5, "alarm_force_n": 6.5}}
    )
    return replay_flight(synthetic_flight(), cfg, MASS, "test")


def test_csv_summary_and_text(tmp_path, synthetic_result):
    r = synthetic_result
    path = write_csv(r, tmp_path / "out.csv")
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS and len(rows) == r.time_s.size
    k = len(rows) // 2
    assert float(rows[k]["fy_n"]) == pytest.approx(r.force_n[k, 1], abs=1e-4)
    assert float(rows[k]["fy_m_s2"]) == pytest.approx(r.force_n[k, 1] / MASS, abs=1e-4)
    assert rows[k]["mode"] == "GUIDED" and rows[k]["flying"] == "1"
    summary = json.loads(json.dumps(summarize(r)))  # JSON-clean
    assert [p["mode"] for p in summary["phases"]] == ["GUIDED"]
    peak = summary["phases"][0]["peak_force_n"]
    assert peak == pytest.approx(np.nanmax(r.force_magnitude_n), abs=1e-3)
    assert summary["phases"][0]["mean_force_points_to_deg"] == pytest.approx(90.0, abs=15.0)
    # 1.05 kg levels (5.5 / 6.5 N) on a force that peaks ~3.6 N: nothing fires
    assert summary["warning"]["fired_at_s"] == [] and summary["alarm"]["flight_time_above_s"] == 0.0
    text = format_text(summary)
    assert "GUIDED flying" in text and "warning: > 5.50 N" in text


def test_plot_writes_a_png(tmp_path, synthetic_result):
    path = plot(synthetic_result, tmp_path / "fig" / "wind.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000


def test_command_line_on_a_real_log(tmp_path, capsys):
    log = DATA / "w5" / "00000001.BIN"
    status = cli_main(
        [
            "-q",
            "replay",
            str(log),
            "--mass-kg",
            "3",
            "--out",
            str(tmp_path),
            "--json",
            "--plot",
            str(tmp_path / "w5.png"),
        ]
    )
    summary = json.loads(capsys.readouterr().out)
    assert status == 0 and summary["mass_kg"] == 3.0 and summary["mass_source"] == "--mass-kg"
    assert Path(summary["csv"]).name == f"{output_stem(log)}-wind.csv" == "00000001_bin-wind.csv"
    assert json.loads(Path(summary["summary_json"]).read_text())["phases"] == summary["phases"]
    assert (tmp_path / "w5.png").is_file()
    # the same flight without --mass-kg: newtons scale with the assumed mass, m/s^2 do not
    assert cli_main(["-q", "replay", str(log), "--out", str(tmp_path / "m"), "--json"]) == 0
    light = json.loads(capsys.readouterr().out)
    assert light["mass_kg"] == CONFIG.vehicle.mass_kg
    assert light["peak_flying"]["accel_m_s2"] == pytest.approx(summary["peak_flying"]["accel_m_s2"], rel=1e-6)
    assert light["peak_flying"]["force_n"] == pytest.approx(
        summary["peak_flying"]["force_n"] * CONFIG.vehicle.mass_kg / 3.0, rel=1e-4
    )
