"""``stwind-companion check`` against the fake ArduCopter: passes when set up, and each
failure names the problem and its fix."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import threading

import pytest
import yaml
from pacing import paced
from sitl_client import QUICK_BOOT

from sitl.autopilot.params import PAPER_VEHICLE_AUTOPILOT
from sitl.config import load_sitl_config
from sitl.server import FakeAutopilot, free_port
from stwind_companion.cli import main
from stwind_companion.config import load_config
from stwind_companion.service import check_autopilot, check_link
from stwind_companion.service.check import FAIL, INFO, PASS, CheckReport, run_check

SPEEDUP = paced(10.0)
KEY_HEX = "5a" * 32


def write_yaml(path, data) -> str:
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_check_passes_against_stwind_sitl(tmp_path):
    """The real thing: ``stwind-sitl`` and ``stwind-companion check`` as processes."""
    sitl_cfg = write_yaml(
        tmp_path / "sitl.yaml", {"autopilot": {"guid_options": 8, "boot": QUICK_BOOT, **PAPER_VEHICLE_AUTOPILOT}}
    )
    companion_cfg = write_yaml(
        tmp_path / "companion.yaml", {"logging": {"log_dir": str(tmp_path / "logs")}, "link": BUSY_MACHINE_LINK}
    )
    sitl = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sitl.cli",
            "--connect",
            "udpin:127.0.0.1:0",
            "--speedup",
            str(SPEEDUP),
            "--config",
            sitl_cfg,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        port = int(re.search(r"port (\d+)", sitl.stdout.readline()).group(1))
        booted = threading.Event()

        def watch_log():  # the fake firmware logs its STATUSTEXTs
            for line in sitl.stderr:
                if "EKF3 IMU0 is using GPS" in line:
                    booted.set()

        threading.Thread(target=watch_log, daemon=True).start()
        assert booted.wait(20.0)
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "stwind_companion.cli",
                "-q",
                "check",
                "--connect",
                f"udpout:127.0.0.1:{port}",
                "--config",
                companion_cfg,
                "--time-scale",
                str(SPEEDUP),
                "--json",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        sitl.terminate()
        sitl.wait(10)
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(done.stdout)
    status = {i["name"]: i["status"] for i in report["items"]}
    assert report["ok"] and set(status.values()) <= {PASS, INFO}
    for name in (
        "interpreter",
        "config",
        "log folder",
        "heartbeat",
        "MAVLink version",
        "signing",
        "rate ATTITUDE",
        "rate LOCAL_POSITION_NED",
        "rate EKF_STATUS_REPORT",
        "EKF",
        "GUID_OPTIONS",
        "GUID_TIMEOUT",
        "loop latency",
        "ANGLE_MAX",
    ):
        assert status[name] == PASS, name
    detail = {i["name"]: i["detail"] for i in report["items"]}
    measured = float(detail["rate LOCAL_POSITION_NED"].split(" Hz")[0])
    assert 0.8 * 50.0 <= measured <= 1.2 * 50.0  # measured in vehicle time at 10x speed-up
    assert "pymavlink 2." in detail["libraries"]
    assert detail["ANGLE_MAX"].startswith("45 deg: LAND holds 10.3 N")
    assert sitl.returncode == 0


def fake(autopilot: dict, scenario: dict = PAPER_VEHICLE_AUTOPILOT):
    """The fake autopilot, booted: ArduCopter 4.7's defaults with GUID_OPTIONS 8, the
    ``scenario``'s parameters (by default the paper vehicle's) and ``autopilot`` on top."""
    config = load_sitl_config(overrides={"autopilot": {"boot": QUICK_BOOT, "guid_options": 8, **scenario, **autopilot}})
    fa = FakeAutopilot(config, ["udpin:127.0.0.1:0"], speedup=SPEEDUP).start()
    assert fa.wait_sim_time(QUICK_BOOT["ekf_position_s"] + 0.2, timeout_s=10.0)
    return fa


BUSY_MACHINE_LINK = {"latency_max_s": 0.15}
"""At speed-up 10 a stall of a busy test machine counts tenfold in the loop latency."""


def check(tmp_path, companion: dict, url: str):
    companion = {"logging": {"log_dir": str(tmp_path / "logs")}, "link": BUSY_MACHINE_LINK, **companion}
    return run_check(
        write_yaml(tmp_path / "companion.yaml", companion),
        url,
        time_scale=SPEEDUP,
        heartbeat_timeout_s=3.0,
        rate_window_s=1.0,
    )


def check_fake(tmp_path, autopilot: dict, companion: dict | None = None):
    """``check`` against a fake booted with ``autopilot`` (see :func:`fake`), then stopped."""
    fa = fake(autopilot)
    try:
        return check(tmp_path, companion or {}, f"udpout:127.0.0.1:{fa.port}")
    finally:
        fa.stop()


def key_file(tmp_path, mode: int, key_hex: str = KEY_HEX) -> str:
    path = tmp_path / "signing.key"
    path.write_text(key_hex + "\n")
    os.chmod(path, mode)
    return str(path)


# (autopilot overrides, companion overrides or a function of tmp_path, {failing item: (detail text, fix text)})
CASES = {
    "GUID_OPTIONS missing bit 3": (
        {"guid_options": 0},
        {},
        {
            "GUID_OPTIONS": (
                "GUID_OPTIONS is 0: without bit 3 (value 8) ArduCopter reads SET_ATTITUDE_TARGET.thrust as a "
                "climb rate",
                "set GUID_OPTIONS to 8 on the autopilot",
            )
        },
    ),
    "wrong sysid": (
        {"sysid": 2},
        {},
        {"heartbeat": ("no HEARTBEAT from sysid 1", "SYSID_THISMAV before 4.7) = mavlink.target_system")},
    ),
    "unhealthy EKF": (
        {"faults": {"ekf_unhealthy_start_s": 0.0, "ekf_unhealthy_duration_s": 1000.0}},
        {},
        {
            "EKF": (
                "missing VELOCITY_HORIZ|POS_HORIZ_REL|POS_HORIZ_ABS|PRED_POS_HORIZ_REL|PRED_POS_HORIZ_ABS; variance "
                "velocity 1.50, horizontal position 1.50 not below FS_EKF_THRESH 0.8",
                "wait for a 3D GPS fix",
            ),
            "rate LOCAL_POSITION_NED": ("0.0 Hz of 50 Hz", "only once the EKF has a position"),
        },
    ),
    "world-readable key": (
        {"signing_key_hex": KEY_HEX},
        lambda p: {"mavlink": {"signing_key_file": key_file(p, 0o644)}},
        {"signing key": ("readable by other users (mode 644)", "chmod 600")},
    ),
    "key of another vehicle": (
        {"signing_key_hex": KEY_HEX},
        lambda p: {"mavlink": {"signing_key_file": key_file(p, 0o600, "a5" * 32)}},
        {"heartbeat": ("no HEARTBEAT from sysid 1", "SYSID_THISMAV")},
    ),
    "autopilot signs, companion does not": (
        {"signing_key_hex": KEY_HEX},
        {},
        {"signing": ("the autopilot signs its messages", "set mavlink.signing_key_file")},
    ),
    "slow link": (
        {"faults": {"latency_s": 0.2}},
        {},
        {"loop latency": ("limit link.latency_max_s 150 ms: the laws would limit-cycle", "use a faster link")},
    ),
    "fixed alarm level at ANGLE_MAX 30 deg": (
        {"angle_max_deg": 30.0},
        {"alarm": {"warn_force_n": 5.5, "alarm_force_n": 6.5}},
        {"ANGLE_MAX": ("30 deg: LAND holds 5.9 N", "raise ANGLE_MAX to 41 deg")},
    ),
    "alarm fraction above 75 %": (
        {},
        {"alarm": {"alarm_fraction": 0.8}},
        {
            "ANGLE_MAX": (
                "wind alarm at 8.24 N = 80 % of it (alarm.alarm_fraction 0.8)",
                "set alarm.alarm_fraction to 0.75",
            )
        },
    ),
    "ANGLE_MAX above the companion's tilt limit": (
        {"angle_max_deg": 60.0},
        {},
        {
            "ANGLE_MAX": (
                "above the 8.6 N the companion itself holds at limits.angle_max_deg 40",
                "raise limits.angle_max_deg to 48",
            )
        },
    ),
}


@pytest.mark.parametrize("timeout_s,drift_m,recommends", [(3.0, 37.0, True), (0.5, 1.0, False), (0.1, 0.0, False)])
def test_check_says_what_drift_guid_timeout_allows(tmp_path, timeout_s, drift_m, recommends):
    """The vehicle flies the last target GUID_TIMEOUT (at least 0.1 s): at the 40 deg tilt
    limit that is 1/2 g tan(40 deg) t^2 off the path; above 1 s check recommends 0.5 s."""
    report = check_fake(tmp_path, {"guid_timeout_s": timeout_s})
    item = report.item("GUID_TIMEOUT")
    assert item.status == PASS
    assert f"drift while held: up to {drift_m:.1f} m at the 40 deg tilt limit" in item.detail, item.detail
    assert ("recommended 0.5 s (drift up to 1.0 m): param set GUID_TIMEOUT 0.5" in item.detail) == recommends


@pytest.mark.parametrize("installed", [True, False])
def test_check_reports_the_companion_watchdog(tmp_path, installed):
    """With the watchdog script the autopilot answers STW_WD_TMO / STW_WD_MODE: PASS with its
    mode and timeout; without, INFO (stock ArduCopter flies the companion) with the fix."""
    report = check_fake(tmp_path, {"companion_watchdog": installed})
    item = report.item("companion watchdog")
    if installed:
        assert item.status == PASS and item.detail.startswith("installed: mode 17 (BRAKE) 0.3 s"), item.detail
    else:
        assert item.status == INFO and item.detail.startswith("not installed"), item.detail
        assert "stwind_watchdog.lua to APM/scripts/" in item.fix and "SCR_ENABLE 1" in item.fix, item.fix


@pytest.mark.parametrize("case", list(CASES))
def test_check_fails_with_the_right_message(tmp_path, case):
    autopilot, companion, expected = CASES[case]
    report = check_fake(tmp_path, autopilot, companion(tmp_path) if callable(companion) else companion)
    assert not report.ok
    assert {i.name for i in report.failures} == set(expected), report.text()
    for name, (detail, fix) in expected.items():
        item = report.item(name)
        assert detail in item.detail and fix in item.fix, item


def test_check_fails_without_heartbeat_and_says_how_to_fix_it(tmp_path, capsys):
    url = f"udpout:127.0.0.1:{free_port()}"  # nobody there
    cfg = write_yaml(tmp_path / "c.yaml", {"logging": {"log_dir": str(tmp_path / "logs")}})
    assert main(["-q", "check", "--connect", url, "--config", cfg, "--timeout", "3", "--time-scale", "10"]) == 1
    out = capsys.readouterr().out
    assert re.search(r"FAIL\s+heartbeat\s+no HEARTBEAT from sysid 1 on udpout:127\.0\.0\.1:\d+ within 3 s", out)
    assert "fix: the autopilot must send MAVLink to this URL: on Navio2 `-C udp:127.0.0.1:14550`" in out
    assert out.rstrip().endswith("failed: NOT ready to fly")
    assert main(["check", "--timeout", "-1"]) == 2  # bad arguments: a one-line error


def test_check_passes_on_a_signed_link_and_reports_host_problems_without_a_vehicle(tmp_path):
    report = check_fake(
        tmp_path, {"signing_key_hex": KEY_HEX}, {"mavlink": {"signing_key_file": key_file(tmp_path, 0o600)}}
    )
    assert report.ok, report.text()
    assert report.item("signing").detail.startswith("signed with our key:")
    assert report.item("signing key").status == PASS
    # An invalid config file: reported as a failed item, nothing else is tried.
    bad = run_check(write_yaml(tmp_path / "bad.yaml", {"alarm": {"alarm_force_n": -1}}), "udpout:127.0.0.1:9")
    assert [i.name for i in bad.failures] == ["config"] and "alarm.alarm_force_n: must be > 0" in bad.failures[0].detail
    # A log folder that cannot be created (its parent is a file).
    (tmp_path / "afile").write_text("")
    blocked = check(
        tmp_path, {"logging": {"log_dir": str(tmp_path / "afile" / "logs")}}, f"udpout:127.0.0.1:{free_port()}"
    )
    assert blocked.item("log folder").status == FAIL and "LogsDirectory=" in blocked.item("log folder").fix


@pytest.fixture(scope="module")
def stock_arducopter():
    """The fake with ArduCopter 4.7's defaults (ANGLE_MAX 30 deg, MOT_THST_HOVER 0.35 learned in
    flight), GUID_OPTIONS 8 and its EKF healthy: what a user's vehicle boots with."""
    fa = fake({}, scenario={})
    yield fa
    fa.stop()


@pytest.mark.parametrize("mass_kg", [0.5, 1.05, 3.0, 6.0, 10.0])
def test_default_config_with_only_a_mass_passes_against_stock_arducopter(tmp_path, stock_arducopter, mass_kg):
    """``vehicle: {mass_kg: M}`` is the whole user config: the alarm levels follow LAND's capacity."""
    report = check(tmp_path, {"vehicle": {"mass_kg": mass_kg}}, f"udpout:127.0.0.1:{stock_arducopter.port}")
    assert report.ok, report.text()
    capacity = mass_kg * 9.80665 * math.tan(math.radians(30.0))
    angle = report.item("ANGLE_MAX").detail
    assert angle.startswith(f"30 deg: LAND holds {capacity:.1f} N") and "= 63 % of it" in angle
    profile = report.item("vehicle profile")
    assert profile.status == PASS
    for shown in (
        "MOT_THST_HOVER 0.35",
        "MOT_HOVER_LEARN 2",
        "MOT_THST_EXPO 0.65",
        "MOT_SPIN_MIN 0.15",
        "MOT_SPIN_MAX 0.95",
        "implies thrust-to-weight 2.86",
    ):
        assert shown in profile.detail, profile.detail


class _Params:
    """A vehicle answering only PARAM reads, for the profile item on its own."""

    def __init__(self, **values):
        self.values = values

    def try_read_param(self, name):
        return self.values.get(name)


@pytest.mark.parametrize(
    "hover, status, text",
    [
        (0.9, FAIL, "implies thrust-to-weight 1.11 (max thrust 11.4 N) < 1.2"),
        (
            0.6,
            PASS,
            "limits.thrust_max 18.9 N is above it (the autopilot caps the throttle at 1: vehicle.thrust_to_weight 1.67",
        ),
        (None, INFO, "no hover throttle"),
    ],
)
def test_profile_against_the_autopilots_hover_throttle(hover, status, text):
    """A hover throttle implying thrust-to-weight < 1.2 contradicts the profile: FAIL with the fix."""
    report = CheckReport("test")
    check_autopilot.profile(report, load_config(), _Params(MOT_THST_HOVER=hover, MOT_THST_EXPO=0.65))
    item = report.item("vehicle profile")
    assert item.status == status and text in item.detail, item
    if status == FAIL:
        assert "check vehicle.mass_kg (1.05 kg) is the take-off mass" in item.fix


def test_a_rate_is_judged_with_one_message_of_phase():
    """A window starts anywhere in a stream's period: 1 message of a 2 Hz stream in 1 s
    (or 2 of 1 Hz in 3 s) is the full rate seen at an unlucky phase; 1 in 3 s is not."""
    assert check_link.rate_ok(1, 1.0, 2.0, 0.8) and check_link.rate_ok(2, 3.0, 1.0, 0.8)
    assert not check_link.rate_ok(1, 3.0, 2.0, 0.8)
    assert check_link.rate_ok(39, 1.0, 50.0, 0.8) and not check_link.rate_ok(38, 1.0, 50.0, 0.8)
