"""The systemd unit and the drone's example config.

``systemd-analyze verify`` checks that ExecStart's binary exists, so it runs on a copy
of the unit whose interpreter is this test's own (``sys.executable``); everything else
is the shipped file. Without systemd-analyze the test is skipped with the reason.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from stwind_companion.app.runner import POLL_S
from stwind_companion.config import load_config
from stwind_companion.service.notify import PINGS_PER_WATCHDOG_PERIOD

ROOT = Path(__file__).resolve().parent.parent
UNIT = ROOT / "systemd" / "stwind-companion.service"
EXAMPLE_CONFIG = ROOT / "systemd" / "config.yaml"
VENV_PYTHON = "/opt/stwind-companion/venv/bin/python"


def unit_entries() -> dict[str, list[str]]:
    """``Section.Key`` -> values in order (systemd keys may repeat, e.g. DeviceAllow)."""
    entries: dict[str, list[str]] = {}
    section = None
    for line in UNIT.read_text().splitlines():
        line = line.strip()
        if not line or line.startswith(("#", ";")):
            continue
        if line.startswith("["):
            section = line.strip("[]")
            continue
        key, _, value = line.partition("=")
        entries.setdefault(f"{section}.{key}", []).append(value)
    return entries


def one(entries, key: str) -> str:
    values = entries[key]
    assert len(values) == 1, (key, values)
    return values[0]


def seconds(text: str) -> float:
    m = re.fullmatch(r"(\d+(?:\.\d+)?)s?", text)
    assert m, text
    return float(m[1])


def unit_copy(tmp_path) -> Path:
    text = UNIT.read_text()
    assert VENV_PYTHON in text
    path = tmp_path / UNIT.name
    path.write_text(text.replace(VENV_PYTHON, sys.executable))
    return path


def systemd_analyze() -> str:
    tool = shutil.which("systemd-analyze")
    if tool is None:
        pytest.skip("systemd-analyze not installed (apt-get install systemd): the unit file is not verified here")
    return tool


def test_systemd_analyze_verify_accepts_the_unit(tmp_path):
    tool = systemd_analyze()
    done = subprocess.run([tool, "verify", str(unit_copy(tmp_path))], capture_output=True, text=True, timeout=60)
    ours = [line for line in (done.stdout + done.stderr).splitlines() if UNIT.name in line]
    assert done.returncode == 0 and not ours, done.stdout + done.stderr


def test_unit_exposure_is_low_in_systemd_analyze_security(tmp_path):
    tool = systemd_analyze()
    probe = subprocess.run([tool, "security", "--help"], capture_output=True, text=True)
    if "--offline" not in probe.stdout:
        pytest.skip("this systemd-analyze has no `security --offline` (systemd < 250)")
    done = subprocess.run(
        [tool, "security", "--offline=true", "--threshold=20", str(unit_copy(tmp_path))],
        capture_output=True,
        text=True,
        timeout=60,
    )
    score = re.search(r"Overall exposure level for \S+: (\d+\.\d)", done.stdout)
    assert score, done.stdout + done.stderr
    print(f"\nsystemd-analyze security: exposure {score[1]} (0 = fully confined, 10 = exposed)")
    assert done.returncode == 0 and float(score[1]) <= 2.0


def test_unit_settings_match_the_service_behaviour():
    e = unit_entries()
    assert one(e, "Service.Type") == "notify" and one(e, "Service.Restart") == "on-failure"
    after = one(e, "Unit.After").split()
    assert "network-online.target" in after and "arducopter.service" in after
    assert one(e, "Unit.Wants") == "network-online.target"
    assert not [k for k in e if k in ("Unit.Requires", "Unit.BindsTo", "Unit.Requisite")]  # never tied to ArduCopter
    assert one(e, "Service.User") == "stwind" and one(e, "Service.SupplementaryGroups") == "dialout"
    assert one(e, "Service.StateDirectory") == one(e, "Service.LogsDirectory") == "stwind-companion"
    for key, value in {
        "NoNewPrivileges": "yes",
        "ProtectSystem": "strict",
        "ProtectHome": "yes",
        "PrivateTmp": "yes",
        "PrivateDevices": "no",
        "CapabilityBoundingSet": "",
        "SystemCallFilter": "@system-service",
        "RestrictAddressFamilies": "AF_UNIX AF_INET AF_INET6",
    }.items():
        assert value in e[f"Service.{key}"], key
    assert "char-ttyAMA rw" in e["Service.DeviceAllow"]  # the Pi's UART for a serial link
    # The stop timeout leaves room to confirm the exit mode.
    config = load_config()
    assert seconds(one(e, "Service.TimeoutStopSec")) > config.service.exit_confirm_timeout_s + 5.0
    # A hung loop is caught within seconds; the loop itself never waits more than 50 ms
    # (POLL_S), so even at a quarter of WatchdogSec a ping is never late.
    watchdog_s = seconds(one(e, "Service.WatchdogSec"))
    assert 1.0 <= watchdog_s <= 10.0 and watchdog_s / PINGS_PER_WATCHDOG_PERIOD > 10 * POLL_S


def test_execstart_is_a_valid_run_command_of_this_project():
    e = unit_entries()
    argv = one(e, "Service.ExecStart").split()
    assert argv[:4] == [VENV_PYTHON, "-m", "stwind_companion.cli", "run"]
    assert argv[argv.index("--config") + 1] == "/etc/stwind-companion/config.yaml"
    connect = dict(v.split("=", 1) for v in e["Service.Environment"])["STWIND_CONNECT"]
    assert argv[argv.index("--connect") + 1] == "${STWIND_CONNECT}"
    # The same arguments parse (--help ends the run before anything connects).
    cmd = [sys.executable, *argv[1:]]
    cmd[cmd.index("${STWIND_CONNECT}")] = connect
    done = subprocess.run([*cmd, "--help"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "--connect URL" in done.stdout, done.stderr
    assert connect == load_config(EXAMPLE_CONFIG).mavlink.connect


def test_example_config_loads_and_logs_to_the_logs_directory():
    config = load_config(EXAMPLE_CONFIG)
    assert config.logging.log_dir == "/var/log/" + one(unit_entries(), "Service.LogsDirectory")
    assert config.supervisor.engage == "on_guided" and config.service.exit_mode == "LAND"
