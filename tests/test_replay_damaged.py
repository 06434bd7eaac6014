"""Damaged and incomplete logs: read as far as they go with a warning, or fail
with one line naming what is missing; never a traceback."""

import json
import random
from pathlib import Path

import numpy as np
import pytest

from stwind_companion.cli import main as cli_main
from stwind_companion.config import load_config, replace_in
from stwind_companion.replay import LogError, dataflash, replay_flight, replay_log, tlog

DATA = Path(__file__).resolve().parent / "data" / "arducopter-sitl"  # README there
W5_BIN, W5_TLOG = DATA / "w5" / "00000001.BIN", DATA / "w5" / "flight.tlog"
CONFIG = load_config()
HOLD = (63.6, 68.6)  # the steady hold of w5 (flight.json), vehicle boot time


def hold_accel(result) -> float:
    sel = (result.time_s >= HOLD[0]) & (result.time_s <= HOLD[1]) & result.valid
    return float(np.hypot(*result.accel_m_s2[sel].mean(axis=0)))


@pytest.fixture(scope="module")
def reference():
    return {"bin": replay_log(W5_BIN, CONFIG, 3.0), "tlog": replay_log(W5_TLOG, CONFIG, 3.0)}


def flip_bits(data: bytes, count: int, seed: int) -> bytes:
    out = bytearray(data)
    rng = random.Random(seed)
    for _ in range(count):
        k = rng.randrange(4096, len(out))  # past the format definitions at the start
        out[k] ^= 1 << rng.randrange(8)
    return bytes(out)


@pytest.mark.parametrize("log", [W5_BIN, W5_TLOG], ids=["bin", "tlog"])
def test_truncated_copy_is_read_up_to_the_cut(tmp_path, reference, log):
    data = log.read_bytes()
    cut = tmp_path / log.name
    cut.write_bytes(data[: int(len(data) * 0.6) + 7])  # mid-message, after the hold
    result = replay_log(cut, CONFIG, 3.0)
    ref = reference["bin" if log.suffix == ".BIN" else "tlog"]
    assert any("truncated" in w for w in result.warnings)
    assert 75.0 < result.time_s[-1] < ref.time_s[-1] - 20.0
    assert hold_accel(result) == pytest.approx(hold_accel(ref), rel=1e-9)  # same data up to the cut


@pytest.mark.parametrize("log", [W5_BIN, W5_TLOG], ids=["bin", "tlog"])
def test_bit_flipped_copy_reads_past_the_damage(tmp_path, reference, log):
    bad = tmp_path / log.name
    bad.write_bytes(flip_bits(log.read_bytes(), 200, seed=7))
    result = replay_log(bad, CONFIG, 3.0)
    ref = reference["bin" if log.suffix == ".BIN" else "tlog"]
    text = " ".join(result.warnings)
    assert ("corrupt" in text or "damaged" in text) and "bad" in text
    assert result.time_s[-1] == pytest.approx(ref.time_s[-1], abs=0.5)  # read to the end
    assert hold_accel(result) == pytest.approx(hold_accel(ref), rel=0.05)


def test_zeroed_block_in_a_dataflash_log(tmp_path, reference):
    data = bytearray(W5_BIN.read_bytes())
    data[2_000_000:2_010_000] = bytes(10_000)  # a lost flash page range (t ~ 80 s)
    bad = tmp_path / "zeroed.BIN"
    bad.write_bytes(bytes(data))
    result = replay_log(bad, CONFIG, 3.0)
    assert any("bad bytes" in w for w in result.warnings)
    assert hold_accel(result) == pytest.approx(hold_accel(reference["bin"]), rel=1e-9)


def test_cli_on_a_damaged_log_warns_and_succeeds(tmp_path, capsys):
    bad = tmp_path / "flight.tlog"
    bad.write_bytes(flip_bits(W5_TLOG.read_bytes(), 100, seed=3)[:500_000])
    status = cli_main(["-q", "replay", str(bad), "--mass-kg", "3", "--out", str(tmp_path), "--json"])
    captured = capsys.readouterr()
    assert status == 0 and "Traceback" not in captured.err
    summary = json.loads(captured.out)
    assert any("truncated" in w for w in summary["log_warnings"])
    assert Path(summary["csv"]).is_file() and Path(summary["summary_json"]).is_file()


@pytest.mark.parametrize(
    "content", [b"", b"hello, not a log\n" * 100, bytes(range(256)) * 50], ids=["empty", "text", "binary"]
)
@pytest.mark.parametrize("suffix", [".BIN", ".tlog", ".dat"])
def test_not_a_log_is_a_one_line_error(tmp_path, capsys, content, suffix):
    junk = tmp_path / f"junk{suffix}"
    junk.write_bytes(content)
    with pytest.raises(LogError):
        replay_log(junk, CONFIG, 3.0)
    status = cli_main(["-q", "replay", str(junk), "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("stwind-companion replay: error: ")


def test_missing_file_and_bad_mass(tmp_path, capsys):
    assert cli_main(["-q", "replay", str(tmp_path / "nope.BIN")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert cli_main(["-q", "replay", str(W5_BIN), "--mass-kg", "-1", "--out", str(tmp_path)]) == 2
    assert "mass must be positive" in capsys.readouterr().err


@pytest.fixture(scope="module")
def bin_records():
    return dataflash.read_records(W5_BIN)


@pytest.fixture(scope="module")
def tlog_records():
    return tlog.read_records(W5_TLOG)


def without(records, *types):
    return {k: ([] if k in types else v) for k, v in records.items()}


@pytest.mark.parametrize(
    "types, named",
    [
        (("ATT",), "ATT"),
        (("CTUN",), "CTUN"),
        (("XKF1", "POS"), "XKF1/NKF1"),
    ],
)
def test_dataflash_lacking_a_message_names_it(bin_records, types, named):
    records, warnings = bin_records
    with pytest.raises(LogError, match=named.replace("/", "/")):
        dataflash.flight_from_records(W5_BIN, without(records, *types), CONFIG.replay, list(warnings))


NO_LEARNING = replace_in(CONFIG, "replay.learn_thrust_scale", False)


def test_dataflash_without_hover_throttle(bin_records, reference):
    records, warnings = bin_records

    class OldCtun:  # a CTUN from before ThH was logged
        def __init__(self, m):
            self.TimeUS, self.ThO = m.TimeUS, m.ThO

    old = dict(
        records,
        CTUN=[OldCtun(m) for m in records["CTUN"]],
        PARM=[p for p in records["PARM"] if p.Name != "MOT_THST_HOVER"],
    )
    with pytest.raises(LogError, match="MOT_THST_HOVER"):  # needed as is without the learned scale
        dataflash.flight_from_records(W5_BIN, old, NO_LEARNING.replay, list(warnings))
    # with it, ArduCopter's default is only the starting point
    flight = dataflash.flight_from_records(W5_BIN, old, CONFIG.replay, list(warnings))
    assert flight.thrust_ratio.source == "CTUN.ThO / MOT_THST_HOVER default"
    assert any("no MOT_THST_HOVER" in w for w in flight.warnings)
    assert hold_accel(replay_flight(flight, CONFIG, 3.0, "test")) == pytest.approx(
        hold_accel(reference["bin"]), rel=0.01
    )
    flight = dataflash.flight_from_records(W5_BIN, dict(old, PARM=records["PARM"]), NO_LEARNING.replay, list(warnings))
    assert flight.thrust_ratio.source == "CTUN.ThO / MOT_THST_HOVER" and flight.hover_throttle == pytest.approx(0.39)
    overridden = dataflash.flight_from_records(
        W5_BIN, old, replace_in(NO_LEARNING, "replay.hover_throttle", 0.37).replay, list(warnings)
    )
    assert overridden.hover_throttle == pytest.approx(0.37)


def test_dataflash_without_ekf_falls_back_to_pos(bin_records, reference):
    records, warnings = bin_records
    flight = dataflash.flight_from_records(W5_BIN, without(records, "XKF1"), CONFIG.replay, list(warnings))
    assert flight.velocity.source.startswith("POS") and any("POS" in w for w in flight.warnings)
    result = replay_flight(flight, CONFIG, 3.0, "test")
    assert hold_accel(result) == pytest.approx(hold_accel(reference["bin"]), rel=0.03)


@pytest.mark.parametrize(
    "types, named",
    [
        (("ATTITUDE",), "ATTITUDE"),
        (("LOCAL_POSITION_NED",), "LOCAL_POSITION_NED"),
        (("ATTITUDE_TARGET", "SERVO_OUTPUT_RAW", "VFR_HUD"), "ATTITUDE_TARGET / SERVO_OUTPUT_RAW / VFR_HUD"),
    ],
)
def test_tlog_lacking_a_message_names_it(tlog_records, types, named):
    records, warnings = tlog_records
    with pytest.raises(LogError, match=named):
        tlog.flight_from_records(W5_TLOG, without(records, *types), CONFIG.replay, list(warnings))


def test_tlog_without_hover_parameter(tlog_records, reference):
    records, warnings = tlog_records
    no_param = dict(records, PARAM_VALUE=[r for r in records["PARAM_VALUE"] if r[1].param_id != "MOT_THST_HOVER"])
    with pytest.raises(LogError, match="MOT_THST_HOVER"):
        tlog.flight_from_records(W5_TLOG, no_param, NO_LEARNING.replay, list(warnings))
    flight = tlog.flight_from_records(W5_TLOG, no_param, CONFIG.replay, list(warnings))
    assert flight.hover_throttle == CONFIG.replay.param_defaults.mot_thst_hover
    assert hold_accel(replay_flight(flight, CONFIG, 3.0, "test")) == pytest.approx(
        hold_accel(reference["tlog"]), rel=0.01
    )
    # an explicitly requested source that the log lacks is named too
    only_servo = replace_in(CONFIG, "replay.tlog_thrust_source", "servo_output_raw").replay
    with pytest.raises(LogError, match="SERVO_OUTPUT_RAW"):
        tlog.flight_from_records(W5_TLOG, without(records, "SERVO_OUTPUT_RAW"), only_servo, list(warnings))
