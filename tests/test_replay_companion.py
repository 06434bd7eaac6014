"""Replay of the companion's own flight log (the demo flight): the
fake autopilot published the true wind force, and the companion raised its alarm live.

The demo flies ``paper-circle`` in a 5 N wind that then ramps past the alarm level; its
flight.tlog holds what the companion received, including NAMED_VALUE_FLOAT SIM_WF_N/E.
"""

from pathlib import Path

import numpy as np
import pytest

from stwind_companion.app.demo import run_demo
from stwind_companion.config import load_config, replace_in
from stwind_companion.replay import replay_log
from stwind_companion.replay.summary import summarize

# the demo flies the config's own vehicle: its alarm levels apply unscaled
CONFIG = replace_in(load_config(), "replay.threshold_scaling", "none")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    status, summary = run_demo(out_dir=tmp_path_factory.mktemp("demo"), plot=False)
    assert status == 0, summary.get("problems")
    result = replay_log(Path(summary["log_folder"]) / "flight.tlog", CONFIG, CONFIG.vehicle.mass_kg)
    return summary, result


def test_estimate_matches_the_true_force_while_the_companion_tracks(demo):
    summary, result = demo
    tracking = next(t for t, _, state, _ in summary["outcome"]["transitions"] if state == "TRACKING")
    alarm = summary["outcome"]["alarm_time_s"]
    true = result.true_force_n
    sel = (
        result.flying
        & result.settled
        & (result.time_s >= tracking)
        & (result.time_s <= alarm)
        & np.isfinite(true[:, 1])
    )
    assert sel.sum() / result.rate_hz > 40.0  # the 5 N circle and the ramp to the alarm
    err = result.force_n[sel] - true[sel]
    rms = np.sqrt(np.mean(np.sum(err**2, axis=1)))
    assert rms < 0.05 * np.hypot(*true[sel].T).mean()  # < 5 % of the wind; measured ~1 %
    assert summarize(result)["truth"]["source"] == "NAMED_VALUE_FLOAT SIM_WF_N/SIM_WF_E"


def test_replay_raises_the_alarm_when_the_companion_did(demo):
    summary, result = demo
    replayed = summarize(result)
    assert replayed["alarm"]["fired_at_s"][0] == pytest.approx(summary["outcome"]["alarm_time_s"], abs=0.3)
    assert replayed["warning"]["fired_at_s"][0] < replayed["alarm"]["fired_at_s"][0]
    # after touchdown the autopilot's land detector does not fire in this wind
    # (docs/arducopter.md#land-and-the-land-detector);
    # the replay sees the ground from the thrust, about when the companion did
    touchdown = summary["outcome"]["touchdown_time_s"]
    last_flying = result.time_s[result.flying][-1]
    assert summary["outcome"]["landed_still_armed"] and touchdown - 1.5 < last_flying < touchdown + 1.0
