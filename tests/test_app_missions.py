"""Missions (config names and YAML files), flight logs and the plot command."""

from __future__ import annotations

import math

import pytest

from stwind_companion import trajectory
from stwind_companion.app import mission as mission_module
from stwind_companion.app.flightlog import COLUMNS, FlightLog, read_cycles
from stwind_companion.app.mission import MissionError, load_mission
from stwind_companion.cli import main
from stwind_companion.config import load_config
from stwind_companion.registry import Registry


@pytest.fixture
def config():
    return load_config()


def test_builtin_missions_use_config_and_start_at_the_origin(config):
    origin = (10.0, -4.0, -3.0)
    for name, duration in (("hover", 30.0), ("circle", 40.0), ("figure8", 40.0), ("line", 12.0 / 0.3 + 5.0)):
        m = load_mission(config, name)
        traj = m.trajectory(origin, 0.7)
        assert m.altitude_m == 2.0 and traj.duration_s == pytest.approx(duration)
        r0 = traj.reference(0.0)
        assert r0.position_ned == pytest.approx(origin) and r0.yaw == 0.7
    circle = load_mission(config, "circle").trajectory(origin, 0.0)
    # paper-circle: (R sin wt, R (1 - cos wt)) around the origin, R 3 m, period 20 s
    assert circle.reference(5.0).position_ned == pytest.approx((13.0, -1.0, -3.0))
    assert circle.reference(0.0).velocity_ned == pytest.approx((3.0 * 2 * math.pi / 20.0, 0.0, 0.0))
    line = load_mission(config, "line").trajectory(origin, 0.0)
    assert line.reference(100.0).position_ned == pytest.approx((10.0, 8.0, -3.0))


def test_waypoint_file_mission(config, tmp_path):
    f = tmp_path / "square.yaml"
    f.write_text(
        "type: waypoints\naltitude_m: 3.5\npoints_ned: [[0, 0, 0], [4, 0, 0], [4, 3, -1]]\nspeed_m_s: 1.0\nhold_s: 2\n"
    )
    m = load_mission(config, str(f))
    assert (m.name, m.kind, m.altitude_m) == ("square", "waypoints", 3.5)
    traj = m.trajectory((1.0, 1.0, -2.0), 0.0)
    assert traj.duration_s == pytest.approx(4.0 + math.sqrt(10.0) + 2.0)
    assert traj.reference(2.0).position_ned == pytest.approx((3.0, 1.0, -2.0))
    assert traj.reference(2.0).velocity_ned == pytest.approx((1.0, 0.0, 0.0))
    assert traj.reference(100.0).position_ned == pytest.approx((5.0, 4.0, -3.0))


def test_a_registered_mission_type_is_flown_from_a_file(config, tmp_path, monkeypatch):
    """The extension point of docs/architecture.md#extension-points: one decorated function."""
    types = Registry("mission type", MissionError)
    for name in mission_module.MISSION_TYPES:
        types.register(name, mission_module.MISSION_TYPES.get(name))
    monkeypatch.setattr(mission_module, "MISSION_TYPES", types)  # this test's type stays in this test

    @mission_module.mission_type("stay", by_name=False, defaults={"hold_s": 3.0}, required=("duration_s",))
    def _stay(p, origin_ned, yaw):
        return trajectory.Hover(duration_s=p["duration_s"] + p["hold_s"], yaw=yaw, origin_ned=origin_ned)

    f = tmp_path / "stay.yaml"
    f.write_text("type: stay\nduration_s: 7\n")
    assert load_mission(config, str(f)).trajectory((0.0, 0.0, -2.0), 0.0).duration_s == pytest.approx(10.0)
    f.write_text("type: stay\nhold_s: 1\n")
    with pytest.raises(MissionError, match="a stay mission needs duration_s"):
        load_mission(config, str(f))
    with pytest.raises(MissionError, match="use one of hover, line, circle, figure8 or"):
        load_mission(config, "stay")  # a file-only type has no config section to fly by name


def test_file_overrides_a_builtin_type_partly(config, tmp_path):
    f = tmp_path / "small.yml"
    f.write_text("type: circle\nradius_m: 1.5\n")
    m = load_mission(config, str(f))
    assert m.params["radius_m"] == 1.5 and m.params["period_s"] == config.mission.circle.period_s


@pytest.mark.parametrize(
    "text,message",
    [
        ("type: spiral\n", "unknown mission type 'spiral'"),
        ("type: circle\nradius: 2\n", "unknown key 'radius' for a circle mission"),
        ("type: circle\nradius_m: -1\n", "radius_m must be > 0"),
        ("type: waypoints\nspeed_m_s: 1\n", "needs points_ned"),
        ("type: waypoints\npoints_ned: [[0, 0]]\n", r"points_ned\[0\] must be a list of 3 numbers"),
        ("type: line\noffset_ned_m: [0, .nan, 0]\n", "must be a finite number"),
        ("- 1\n- 2\n", "a mapping with a 'type'"),
        ("type: [\n", "not valid YAML"),
    ],
)
def test_bad_mission_files_are_clear_errors(config, tmp_path, text, message):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(MissionError, match=message):
        load_mission(config, str(f))


def test_unknown_mission_name_and_missing_file(config, tmp_path):
    with pytest.raises(MissionError, match="unknown mission 'spiral': use one of hover, line, circle, figure8"):
        load_mission(config, "spiral")
    with pytest.raises(MissionError, match="cannot read mission file"):
        load_mission(config, str(tmp_path / "nope.yaml"))


def test_run_with_a_bad_mission_exits_2_before_connecting(tmp_path, capsys):
    code = main(["-q", "run", "--connect", "udpin:127.0.0.1:1", "--mission", "spiral", "--log-dir", str(tmp_path)])
    assert code == 2 and "unknown mission 'spiral'" in capsys.readouterr().err


def _synthetic_flight(folder):
    log = FlightLog(folder)
    for k in range(500):
        t = 10.0 + 0.02 * k
        state = "TRACKING" if k < 400 else "LANDING"
        wind = min(7.0, 0.02 * k)
        log.row(
            {
                "time_s": t,
                "state": state,
                "mode": "GUIDED",
                "armed": 1,
                "commanding": 1,
                "x_m": 3 * math.sin(0.1 * t) + 0.01,
                "y_m": 3 * (1 - math.cos(0.1 * t)),
                "z_m": -2.0,
                "ref_x_m": 3 * math.sin(0.1 * t),
                "ref_y_m": 3 * (1 - math.cos(0.1 * t)),
                "ref_z_m": -2.0,
                "wind_fx_n": 0.1,
                "wind_fy_n": wind,
                "wind_n": math.hypot(0.1, wind),
                "alarm_level": 0,
                "true_wind_fx_n": 0.0,
                "true_wind_fy_n": wind,
                "thrust_scale": 1.1,
            }
        )
    log.event(10.0, "state", "WAITING_HEALTHY -> TRACKING: test")
    log.write_summary(
        {
            "mission": "circle",
            "controller": "sta-observer",
            "alarm_levels_n": {"warn": 5.5, "alarm": 6.5},
            "metrics": {"rmse_m": 0.01, "rmse_steady_m": 0.01},
            "outcome": {"alarm_time_s": 18.0},
        }
    )
    log.close()


def test_flight_log_round_trip_and_plot_command(tmp_path, capsys):
    folder = tmp_path / "flight"
    _synthetic_flight(folder)
    cols = read_cycles(folder)
    assert set(cols) == set(COLUMNS) and len(cols["time_s"]) == 500
    assert cols["state"][0] == "TRACKING" and math.isnan(cols["cmd_thrust_n"][0])
    assert cols["wind_fy_n"][499] == pytest.approx(7.0)
    out = tmp_path / "fig.png"
    assert main(["-q", "plot", str(folder), "--out", str(out)]) == 0
    assert out.stat().st_size > 20000 and str(out) in capsys.readouterr().out
    assert main(["-q", "plot", str(folder)]) == 0 and (folder / "flight.png").exists()
    assert main(["-q", "plot", str(tmp_path / "missing")]) == 2
    assert "cannot read the flight table" in capsys.readouterr().err
