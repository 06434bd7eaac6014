"""Config loading: defaults, partial overrides, and errors naming the key and the file."""

import pytest

from stwind_companion.config import ConfigError, load_config, replace_in


def test_defaults_load_with_paper_vehicle():
    cfg = load_config()
    assert cfg.vehicle.mass_kg == 1.05
    assert cfg.vehicle.inertia_kg_m2 == (3.47e-2, 3.47e-2, 5.31e-2)
    assert abs(cfg.vehicle.max_thrust_n / cfg.vehicle.weight_n - 2.04) < 0.01
    assert cfg.controller.observer.deadband_n == 0.05
    assert cfg.controller.adaptive_sta.z.lambda_ == 5.0


def test_user_file_overrides_only_some_keys(tmp_path):
    f = tmp_path / "user.yaml"
    f.write_text("controller:\n  horizontal:\n    kp: 2.5\nalarm:\n  alarm_force_n: 7.0\n")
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
        ("vehicle:\n  inertia_kg_m2: [1, 2]\n", "vehicle.inertia_kg_m2", "list of 3"),
        ("limits:\n  angle_max_deg: .nan\n", "limits.angle_max_deg", "finite"),
        ("alarm:\n  warn_force_n: 9.0\n", "alarm.warn_force_n", "must not exceed"),
        ("limits:\n  thrust_max_n: 50\n", "limits.thrust_max_n", "exceeds"),
        ("sim: 3\n", "sim", "expected a mapping"),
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


def test_replace_in_copies_nested_fields():
    cfg = load_config()
    new = replace_in(cfg, "controller.adaptive_sta.x.lambda", 9.0)
    assert new.controller.adaptive_sta.x.lambda_ == 9.0
    assert cfg.controller.adaptive_sta.x.lambda_ == 2.5
