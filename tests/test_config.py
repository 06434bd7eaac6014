"""Config loading: defaults, partial overrides, and errors naming the key and the file."""

import math

import pytest
import yaml

from sitl.config import load_sitl_config
from stwind_companion.alarm import WindAlarm
from stwind_companion.config import ConfigError, config_dir, load_config, replace_in
from stwind_companion.frames import GRAVITY_M_S2


def test_every_section_field_is_required():
    """config/default.yaml is the one source of defaults: no schema field has its own
    (the root's source_files is set by the loader), and every section is exported."""
    import dataclasses
    import typing

    from stwind_companion import config

    def sections(cls):
        yield cls
        for tp in typing.get_type_hints(cls).values():
            if dataclasses.is_dataclass(tp):
                yield from sections(tp)

    found = set(sections(config.Config))
    assert len(found) == 27 and {getattr(config, c.__name__) for c in found} == found
    for cls in found:
        for f in dataclasses.fields(cls):
            if (cls, f.name) != (config.Config, "source_files"):
                assert (f.default, f.default_factory) == (dataclasses.MISSING, dataclasses.MISSING), (cls, f.name)


def test_defaults_load_with_paper_vehicle():
    cfg = load_config()
    assert cfg.vehicle.mass_kg == 1.05
    assert cfg.vehicle.max_thrust_n == pytest.approx(21.0, abs=1e-3)
    assert (cfg.limits.thrust_min_n, cfg.limits.thrust_max_n) == (
        pytest.approx(1.0, abs=1e-5),
        pytest.approx(18.9, abs=1e-4),
    )
    assert cfg.controller.observer.deadband_n == 0.05
    assert cfg.controller.adaptive_sta.z.lambda_ == 5.0


def test_user_file_overrides_only_some_keys(tmp_path):
    f = tmp_path / "user.yaml"
    f.write_text("controller:\n  horizontal:\n    kp: 2.5\nalarm:\n  warn_force_n: 6.0\n  alarm_force_n: 7.0\n")
    cfg = load_config(f)
    assert cfg.controller.horizontal.kp == 2.5
    assert cfg.controller.horizontal.k1 == load_config().controller.horizontal.k1
    assert cfg.alarm.alarm_force_n == 7.0
    assert str(f) in cfg.source_files


def test_paper_file_loads():
    from stwind_companion.config import config_dir

    cfg = load_config(config_dir() / "paper.yaml")
    assert cfg.controller.observer.gains_x == (1.0, 0.5, 0.05)
    assert cfg.controller.observer.gains_y == (1.0, 0.4, 0.045)
    assert cfg.controller.horizontal.kp == 1.0


@pytest.mark.parametrize(
    "text, key, message",
    [
        ("controller:\n  horizontal:\n    kq: 1\n", "controller.horizontal.kq", "unknown key"),
        ("controller:\n  horizontal:\n    kp: fast\n", "controller.horizontal.kp", "expected a number"),
        ("controller:\n  horizontal:\n    k1: -1\n", "controller.horizontal.k1", "must be >= 0"),
        ("controller:\n  horizontal:\n    kp: null\n", "controller.horizontal.kp", "missing value"),
        ("controller:\n  name: lqr\n", "controller.name", "must be one of"),
        ("limits:\n  angle_max_deg: .nan\n", "limits.angle_max_deg", "finite"),
        ("alarm:\n  warn_force_n: 9.0\n  alarm_force_n: 8.0\n", "alarm.warn_force_n", "must not exceed"),
        ("alarm:\n  warn_fraction: 0.7\n  alarm_fraction: 0.6\n", "alarm.warn_fraction", "must not exceed"),
        ("alarm:\n  alarm_force_n: 8.0\n", "alarm.alarm_force_n", "give both"),
        ("alarm:\n  alarm_fraction: 1.0\n", "alarm.alarm_fraction", "must be < 1"),
        ("alarm:\n  warn_fraction: 0\n", "alarm.warn_fraction", "must be > 0"),
        ("limits:\n  thrust_max_n: 50\n", "limits.thrust_max_n", "exceeds"),
        (
            "limits:\n  thrust_max_fraction_of_max_thrust: 1.5\n",
            "limits.thrust_max_fraction_of_max_thrust",
            "must be < 1",
        ),
        ("limits:\n  thrust_min_fraction_of_weight: -0.1\n", "limits.thrust_min_fraction_of_weight", "must be > 0"),
        ("vehicle:\n  mass_kg: 0\n", "vehicle.mass_kg", "must be > 0"),
        ("vehicle:\n  mass_kg: -2\n", "vehicle.mass_kg", "must be > 0"),
        ("vehicle:\n  mass_kg: null\n", "vehicle.mass_kg", "missing value"),
        ("vehicle:\n  thrust_to_weight: 1.1\n", "vehicle.thrust_to_weight", "outside [1.2, 6]"),
        ("vehicle:\n  thrust_to_weight: 7\n", "vehicle.thrust_to_weight", "write vehicle.max_thrust_n"),
        ("vehicle:\n  mass_kg: 3.0\n  max_thrust_n: 30\n", "vehicle.max_thrust_n", "1.02 x the weight"),
        ("vehicle:\n  inertia_kg_m2: [1, 2, 3]\n", "vehicle.inertia_kg_m2", "simulator's"),
        ("sim: 3\n", "sim", "sitl/defaults.yaml"),
        ("autopilot:\n  angle_max_deg: 45\n", "autopilot", "--sitl-config"),
        ("bogus_section: {}\n", "bogus_section", "unknown key"),
    ],
)
def test_bad_values_name_key_and_file(tmp_path, text, key, message):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_config(f)
    assert str(f) in str(err.value)
    assert key in str(err.value)
    assert message in str(err.value)


def test_unreadable_and_invalid_yaml(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")
    f = tmp_path / "broken.yaml"
    f.write_text("controller: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(f)


def test_cli_reports_config_error_without_traceback(tmp_path, capsys):
    from stwind_companion.cli import main

    f = tmp_path / "bad.yaml"
    f.write_text("controller:\n  rate_hz: -5\n")
    assert main(["sim", "--scenario", "hover", "--config", str(f)]) == 2
    err = capsys.readouterr().err
    assert "controller.rate_hz" in err and "Traceback" not in err
    f.write_text("sim:\n  physics_rate_hz: -5\n")
    assert main(["sim", "--scenario", "hover", "--sitl-config", str(f)]) == 2
    err = capsys.readouterr().err
    assert "sim.physics_rate_hz" in err and str(f) in err and "Traceback" not in err


def test_replace_in_copies_nested_fields():
    cfg = load_config()
    new = replace_in(cfg, "controller.adaptive_sta.x.lambda", 9.0)
    assert new.controller.adaptive_sta.x.lambda_ == 9.0
    assert cfg.controller.adaptive_sta.x.lambda_ == 2.5


def test_a_profile_of_only_the_mass_scales_thrust_limits_and_alarm_levels(tmp_path):
    """``vehicle: {mass_kg: M}`` alone: limits and alarm follow the vehicle, nothing to invent."""
    f = tmp_path / "mine.yaml"
    f.write_text("vehicle: {mass_kg: 3.0}\n")
    cfg = load_config(f)
    weight = 3.0 * GRAVITY_M_S2
    assert cfg.vehicle.max_thrust_n == pytest.approx(2.03943 * weight)
    assert cfg.limits.thrust_min_n == pytest.approx(0.097116 * weight)
    assert cfg.limits.thrust_max_n == pytest.approx(0.9 * 2.03943 * weight)  # 54.0 N
    alarm = WindAlarm.from_config(cfg, math.radians(30.0))  # stock ANGLE_MAX
    capacity = weight * math.tan(math.radians(30.0))
    assert (alarm.warn_force_n / capacity, alarm.alarm_force_n / capacity) == (
        pytest.approx(0.534137),
        pytest.approx(0.631253),
    )


def test_paper_vehicle_keeps_its_alarm_levels_at_45_deg():
    """The paper's scenarios fly ANGLE_MAX 45 deg: the fractions give their 5.5 N / 6.5 N."""
    alarm = WindAlarm.from_config(load_config(), math.radians(45.0))
    assert (alarm.warn_force_n, alarm.alarm_force_n) == (pytest.approx(5.5, abs=1e-5), pytest.approx(6.5, abs=1e-5))
    unread = WindAlarm.from_config(load_config(), None)  # ANGLE_MAX not reported: ArduCopter's 30 deg
    assert unread.alarm_force_n == pytest.approx(0.631253 * 1.05 * GRAVITY_M_S2 * math.tan(math.radians(30.0)))


def test_old_absolute_newton_keys_still_override(tmp_path):
    f = tmp_path / "old.yaml"
    f.write_text(
        yaml.safe_dump(
            {
                "vehicle": {"mass_kg": 3.0},
                "limits": {"thrust_min_n": 2.0, "thrust_max_n": 54.0},
                "alarm": {"warn_force_n": 11.0, "alarm_force_n": 13.0},
            }
        )
    )
    cfg = load_config(f)
    assert (cfg.limits.thrust_min_n, cfg.limits.thrust_max_n) == (2.0, 54.0)
    alarm = WindAlarm.from_config(cfg, math.radians(45.0))
    assert (alarm.warn_force_n, alarm.alarm_force_n) == (11.0, 13.0)


def test_max_thrust_overrides_thrust_to_weight(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text("vehicle: {mass_kg: 3.0, max_thrust_n: 80.0}\n")
    cfg = load_config(f)
    assert cfg.vehicle.thrust_to_weight == pytest.approx(80.0 / (3.0 * GRAVITY_M_S2))
    assert cfg.limits.thrust_max_n == pytest.approx(72.0)


def test_the_shipped_config_holds_only_the_companions_sections():
    text = yaml.safe_load((config_dir() / "default.yaml").read_text())
    assert set(text) == {
        "vehicle",
        "controller",
        "limits",
        "thrust_scale",
        "alarm",
        "mavlink",
        "link",
        "supervisor",
        "mission",
        "logging",
        "service",
        "replay",
    }
    assert set(text["vehicle"]) == {"mass_kg", "max_thrust_n", "thrust_to_weight"}


def test_sitl_config_is_its_own_and_names_file_and_key(tmp_path):
    cfg = load_sitl_config()
    assert cfg.vehicle.inertia_kg_m2 == (3.47e-2, 3.47e-2, 5.31e-2)
    assert (
        cfg.autopilot.angle_max_deg == 30.0
        and cfg.autopilot.mot_thst_hover == 0.35
        and cfg.autopilot.mot_hover_learn == 2
    )
    f = tmp_path / "plant.yaml"
    for text, key in (
        ("vehicle:\n  frame: hexa\n", "vehicle.frame"),
        ("controller: {}\n", "controller"),
        ("vehicle:\n  max_rotor_speed_rad_s: 300\n", "vehicle.max_rotor_speed_rad_s"),
        ("sim:\n  telemetry_rate_hz: 1000\n", "sim.telemetry_rate_hz"),
        ("autopilot:\n  loop_rate_hz: 300\n", "autopilot.loop_rate_hz"),
    ):
        f.write_text(text)
        with pytest.raises(ConfigError) as err:
            load_sitl_config(f)
        assert str(f) in str(err.value) and key in str(err.value)


def test_paper_quad_preset_is_the_simulators_default_airframe():
    """The preset spells out (with sources) the airframe sitl/defaults.yaml flies by default."""
    preset = load_sitl_config(config_dir() / "vehicles" / "paper-quad.yaml")
    assert preset.vehicle == load_sitl_config().vehicle
    assert preset.autopilot.angle_max_deg == 45.0
    plus = load_sitl_config(config_dir() / "vehicles" / "sitl-plus-3kg.yaml")
    assert plus.vehicle.mass_kg == 3.0 and plus.vehicle.max_thrust_n == pytest.approx(80.3, abs=0.1)


def test_sitl_does_not_import_the_companions_config():
    import subprocess
    import sys

    code = (
        "import sys, sitl.server, sitl.cli, sitl.plant.quadrotor; "
        "assert 'stwind_companion.config' not in sys.modules, sorted(m for m in sys.modules if m.startswith('stwind'))"
    )
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).returncode == 0


def test_sim_and_demo_compose_the_two_configs(tmp_path, caplog):
    from stwind_companion.app.demo import demo_configs, wind_scale
    from stwind_companion.simulation.configs import check_pair, load_plant

    companion, plant = demo_configs()
    assert companion.vehicle.mass_kg == plant.vehicle.mass_kg == 1.05
    assert (plant.autopilot.angle_max_deg, plant.autopilot.mot_thst_hover, plant.autopilot.mot_hover_learn) == (
        45.0,
        0.54,
        0,
    )
    heavy = load_plant("sitl-plus-3kg")
    assert heavy.vehicle.mass_kg == 3.0 and heavy.autopilot.mot_thst_hover == 0.39
    # the demo's winds keep their place between the capacity-relative levels on any vehicle
    assert wind_scale(plant) == 1.0
    assert wind_scale(heavy) == pytest.approx(3.0 * math.tan(math.radians(30.0)) / 1.05)
    with caplog.at_level("WARNING"):
        check_pair(load_config(), heavy)
    assert "write vehicle: {mass_kg: 3} in the companion's --config" in caplog.text
    f = tmp_path / "slow.yaml"
    f.write_text("sim: {physics_rate_hz: 40.0, telemetry_rate_hz: 40.0}\nautopilot: {loop_rate_hz: 40.0}\n")
    with pytest.raises(ConfigError, match="sim.physics_rate_hz 40 Hz .* must be at least controller.rate_hz 50 Hz"):
        check_pair(load_config(), load_plant(path=f))
    with pytest.raises(ConfigError, match="neither a preset .*paper-quad, sitl-plus-3kg"):
        load_plant("no-such-vehicle")
