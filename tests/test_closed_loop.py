"""Closed-loop figures, in sim time on the in-process simulator (noise off
unless said). These are the numbers the project promises: read them as requirements."""

import numpy as np
import pytest

from stwind_companion.config import config_dir, load_config
from stwind_companion.simulation import compute_metrics, get_scenario, run_scenario

CFG = load_config()


def metrics(name, scenario, wind, cfg=CFG, **kw):
    run = run_scenario(cfg, get_scenario(scenario), name, wind_n=wind, **kw)
    return run, compute_metrics(run, run.alarm_levels_n[1], has_observer=name.endswith("observer"))


@pytest.fixture(scope="module")
def circle_5n():
    return {name: metrics(name, "paper-circle", 5.0)[1] for name in ("sta-observer", "sta", "adaptive-sta", "pid")}


def test_hover_in_5n_wind_steady_error_below_1cm():
    run, m = metrics("sta-observer", "hover", 5.0)
    late = run.time_s > 15.0
    err = np.hypot(*(run.position_ned[late, :2] - run.reference_ned[late, :2]).T)
    assert err.max() < 0.01
    assert abs(run.position_ned[-1, 2] + 2.0) < 0.01


def test_paper_circle_5n_meets_the_bar(circle_5n):
    m = circle_5n["sta-observer"]
    assert m.mse_x <= 0.003 and m.mse_y <= 0.003
    assert m.rmse_steady <= 0.01
    assert m.force_rms_err < 0.05 * 5.0
    assert m.max_tilt_deg <= CFG.limits.angle_max_deg + 1e-6


def test_observer_beats_the_baselines_on_the_5n_circle(circle_5n):
    ours = circle_5n["sta-observer"]
    for name in ("sta", "adaptive-sta", "pid"):
        other = circle_5n[name]
        assert ours.mse_x + ours.mse_y < other.mse_x + other.mse_y, name
        assert ours.rmse_steady < other.rmse_steady, name


def test_paper_circle_light_wind():
    _, m = metrics("sta-observer", "paper-circle", 0.2)
    assert m.mse_x <= 0.002 and m.mse_y <= 0.002
    assert m.rmse_steady <= 0.01


def test_paper_gains_observer_is_too_slow_for_the_5n_ramp():
    """Table III's observer lags the 2 s ramp by seconds; the tuned one does not."""
    paper = load_config(config_dir() / "paper.yaml")
    run_p, m_p = metrics("sta-observer", "paper-circle", 5.0, cfg=paper)
    run_d, m_d = metrics("sta-observer", "paper-circle", 5.0)
    at = lambda run, t: run.force_estimate_n[np.searchsorted(run.time_s, t), 1]  # noqa: E731
    assert at(run_d, 9.0) > 4.75  # tuned: within 5 % two seconds after full wind
    assert at(run_p, 9.0) < 4.0  # paper: still far below the 5 N
    assert m_p.mse_y > 5 * m_d.mse_y


def test_noise_on_runs_report_finite_figures_and_are_seeded():
    run_a, m = metrics("sta-observer", "paper-circle", 5.0, noise=True, seed=7, duration_s=20.0)
    run_b, _ = metrics("sta-observer", "paper-circle", 5.0, noise=True, seed=7, duration_s=20.0)
    run_c, _ = metrics("sta-observer", "paper-circle", 5.0, noise=True, seed=8, duration_s=20.0)
    assert np.array_equal(run_a.position_ned, run_b.position_ned)
    assert not np.array_equal(run_a.position_ned, run_c.position_ned)
    assert all(np.isfinite(v) for v in (m.mse_x, m.mse_y, m.rmse_steady, m.force_rms_err))
    assert m.rmse_steady < 0.05


def test_noise_off_is_bit_for_bit_reproducible():
    a, _ = metrics("sta-observer", "paper-circle", 5.0, duration_s=10.0)
    b, _ = metrics("sta-observer", "paper-circle", 5.0, duration_s=10.0)
    assert np.array_equal(a.position_ned, b.position_ned) and np.array_equal(a.command, b.command)


def test_calm_with_noise_gives_no_estimate_above_warning():
    run, m = metrics("sta-observer", "calm", 0.0)
    assert m.peak_force_estimate_n < run.alarm_levels_n[0]
    assert m.warnings == 0 and m.alarms == 0


def test_wind_ramp_alarm_and_landing_in_process():
    run, m = metrics("sta-observer", "wind-ramp", 8.0)
    assert run.alarm_levels_n == pytest.approx((5.5, 6.5), abs=1e-4)  # the paper vehicle's, at its ANGLE_MAX 45 deg
    assert m.alarms == 1 and m.landed
    assert 0.0 < m.detection_delay_s <= CFG.alarm.alarm_hold_s + 1.0
    assert m.max_err < 0.5  # held position while the wind rose to the alarm and landed


def test_scenarios_are_found_by_name_and_an_unknown_one_names_the_known():
    from stwind_companion.simulation import SCENARIOS

    assert SCENARIOS.names() == ("hover", "paper-circle", "paper-line", "wind-ramp", "calm")
    assert all(get_scenario(name).name == name for name in SCENARIOS)
    with pytest.raises(ValueError, match="unknown scenario 'gale'; known: hover, paper-circle, paper-line"):
        get_scenario("gale")
