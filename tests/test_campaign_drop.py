"""The campaign's telemetry_drop_rate: the in-process controller does not get a seeded
fraction of the estimates and the plant holds the last setpoint (simulation/runner.py)."""

from __future__ import annotations

import numpy as np
import pytest

from stwind_companion.config import load_config
from stwind_companion.simulation import get_scenario, run_scenario

CONFIG = load_config(None)


def _fly(rate: float, seed: int = 5):
    return run_scenario(
        CONFIG, get_scenario("paper-circle"), "sta-observer", duration_s=6.0, seed=seed, telemetry_drop_rate=rate
    )


def _held_fraction(run) -> float:
    """Cycles whose command is the previous one exactly: the dropped ones (a live controller
    never repeats its command to the last bit while the vehicle moves)."""
    same = np.all(run.command[1:] == run.command[:-1], axis=1)
    return float(np.mean(same))


def test_no_drops_is_the_plain_run_and_drops_are_seeded():
    plain = run_scenario(CONFIG, get_scenario("paper-circle"), "sta-observer", duration_s=6.0, seed=5)
    assert np.array_equal(_fly(0.0).position_ned, plain.position_ned)
    assert _held_fraction(plain) == 0.0
    dropped = _fly(0.3)
    assert np.array_equal(dropped.position_ned, _fly(0.3).position_ned)  # the same draws for the same seed
    assert not np.array_equal(dropped.command, _fly(0.3, seed=6).command)
    assert dropped.time_s.size == plain.time_s.size  # a row every period, dropped or not
    assert 0.22 < _held_fraction(dropped) < 0.38
    err = np.hypot(*(dropped.position_ned[:, :2] - dropped.reference_ned[:, :2]).T)
    assert err.max() < 0.1  # the circle still flown with 30 % of the samples lost


def test_campaign_rows_carry_the_drop_rate():
    pytest.importorskip("pyarrow")
    from stwind_companion.campaign import simrun
    from stwind_companion.campaign.spec import CampaignError, load_campaign

    data = {
        "name": "drops",
        "scenarios": ["paper-circle"],
        "controllers": ["pid"],
        "grid": {"duration_s": 3.0, "telemetry_drop_rate": [0.0, 0.5]},
    }
    campaign = load_campaign("<drops>", data=data)
    rows = simrun.run_batch(list(campaign.runs), campaign.overrides)
    assert [r["telemetry_drop_rate"] for r in rows] == [0.0, 0.5]
    assert all(r["error"] is None for r in rows)
    assert rows[0]["key"] != rows[1]["key"] and rows[0]["thrust_chatter"] != rows[1]["thrust_chatter"]
    with pytest.raises(CampaignError, match="telemetry_drop_rate"):
        load_campaign("<drops>", data=dict(data, grid={"telemetry_drop_rate": [0.95]}))
