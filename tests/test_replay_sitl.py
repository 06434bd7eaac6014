"""Replay of a telemetry log of the fake autopilot, where the true wind force is known
(error RMS < 5 % of the wind after convergence).

The log is recorded here the way a ground station or the companion records one: every
message the fake ArduCopter sends, with its NAMED_VALUE_FLOAT SIM_WF_N / SIM_WF_E truth.
The vehicle hovers on the fake's own GUIDED position hold, sensor noise on, while the
paper-circle wind force (0 -> 3 N along +y over 2 s from t = 5 s) blows.
"""

import os
import struct
import time

import numpy as np
import pytest
from pacing import paced

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402
from sitl_client import Client, fast_config  # noqa: E402

from sitl.plant.force_profiles import RampForce  # noqa: E402
from sitl.plant.wind import DragModel, ForceWind  # noqa: E402
from sitl.server import FakeAutopilot  # noqa: E402
from stwind_companion.config import load_config, replace_in  # noqa: E402
from stwind_companion.replay import replay_log  # noqa: E402
from stwind_companion.replay.summary import summarize  # noqa: E402

PLANT = fast_config()
CONFIG = load_config()
DURATION_S = 30.0
STREAMS_HZ = {
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 50.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 50.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE_TARGET: 25.0,
    mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 25.0,
    mavlink.MAVLINK_MSG_ID_VFR_HUD: 10.0,
    mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 10.0,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0,
}


@pytest.fixture(scope="module")
def sitl_tlog(tmp_path_factory):
    path = tmp_path_factory.mktemp("sitl") / "flight.tlog"
    wind = ForceWind(RampForce((0.0, 3.0, 0.0), 5.0, 2.0), DragModel.from_config(PLANT.sim.drag))
    with (
        FakeAutopilot(PLANT, speedup=paced(10.0), airborne=True, wind=wind, noise=True, seed=4) as fa,
        path.open("wb") as out,
    ):
        client = Client(fa.port)
        try:
            for msg_id, hz in STREAMS_HZ.items():
                assert client.set_rate(msg_id, hz) == mavlink.MAV_RESULT_ACCEPTED
            client.mav.param_request_list_send(1, 1)  # a ground station's parameter download
            deadline = time.monotonic() + 60.0
            first_ms = None
            while time.monotonic() < deadline:
                msg = client.recv(None, timeout_s=5.0)
                assert msg is not None, "the fake autopilot went silent"
                out.write(struct.pack(">Q", int(time.time() * 1e6)) + msg.get_msgbuf())
                if msg.get_type() == "LOCAL_POSITION_NED":
                    first_ms = first_ms if first_ms is not None else msg.time_boot_ms
                    if msg.time_boot_ms - first_ms > 1000 * DURATION_S:  # the airborne fake's clock need not start at 0
                        break
        finally:
            client.close()
    return path


def truth_report(path, config=CONFIG):
    result = replay_log(path, config, config.vehicle.mass_kg)
    return result, summarize(result)["truth"]


def test_estimate_matches_the_true_force_after_convergence(sitl_tlog):
    result, truth = truth_report(sitl_tlog)
    assert truth is not None and truth["source"] == "NAMED_VALUE_FLOAT SIM_WF_N/SIM_WF_E"
    assert truth["scored_s"] > DURATION_S - 5.0
    true = result.true_force_n  # the truth as logged: 0 N, the ramp, 3 N east
    early = result.time_s < 4.5
    late = (result.time_s > 7.5) & np.isfinite(true[:, 1])  # NaN past the last truth sample
    assert late.sum() > 20 * result.rate_hz
    assert np.nanmax(np.abs(true[early])) < 1e-6 and np.nanmax(np.abs(true[:, 0])) < 1e-6
    assert true[late, 1] == pytest.approx(3.0, abs=1e-6)
    assert 2.5 < truth["mean_true_force_n"] < 3.0
    assert truth["rms_error_fraction"] < 0.05
    # after the ramp: sensor noise makes the RMS (measured ~2.7 %), the bias is small
    steady = (result.time_s > 10.0) & np.isfinite(true[:, 1])
    err = result.force_n[steady] - true[steady]
    assert np.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.05 * 3.0
    assert np.hypot(*err.mean(axis=0)) < 0.01 * 3.0


def test_stale_hover_of_the_fake_is_learned_and_matters(sitl_tlog):
    result, truth = truth_report(sitl_tlog)
    reported = result.flight.params["MOT_THST_HOVER"]
    true_hover = PLANT.vehicle.weight_n / PLANT.vehicle.max_thrust_n
    assert abs(reported - true_hover) / true_hover > 0.05  # the fake reports a stale value
    learned = result.flight.hover_throttle / np.median(result.thrust_scale[result.flying])
    assert learned == pytest.approx(true_hover, rel=0.03)
    _, raw = truth_report(sitl_tlog, replace_in(CONFIG, "replay.learn_thrust_scale", False))
    assert (
        raw["rms_error_fraction"] > 0.05 > truth["rms_error_fraction"]
    )  # docs/method.md#thrust-mapping: the scale error shows


@pytest.mark.parametrize("source", ["servo_output_raw", "vfr_hud"])
def test_ground_station_thrust_sources_on_the_fake(sitl_tlog, source):
    result, truth = truth_report(sitl_tlog, replace_in(CONFIG, "replay.tlog_thrust_source", source))
    assert result.flight.sources["thrust"].startswith(source.upper())
    assert truth["rms_error_fraction"] < 0.05
    assert result.flight.params.get("MOT_THST_EXPO") is not None  # from the parameter download
    assert np.nanmax(result.force_magnitude_n) < 2.0 * 3.0
