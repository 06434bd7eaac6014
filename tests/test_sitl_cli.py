"""``stwind-sitl`` as a subprocess on a free port: ready line, MAVLink, clean exit."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading

from sitl_client import Client, mavlink


def _ready_ports(proc, count: int, timeout_s: float = 20.0) -> list[int]:
    """Ports from the ready lines; a watchdog kills a process that never prints them."""
    watchdog = threading.Timer(timeout_s, proc.kill)
    watchdog.start()
    ports = []
    try:
        while len(ports) < count:
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith("stwind-sitl: ready "):
                ports.append(int(line.split()[-1]))
    finally:
        watchdog.cancel()
    return ports


def test_cli_serves_mavlink_and_exits_cleanly_on_sigint():
    cmd = [
        sys.executable,
        "-m",
        "sitl.cli",
        "--connect",
        "udpin:127.0.0.1:0",
        "--connect",
        "tcpin:127.0.0.1:0",
        "--speedup",
        "5",
        "--airborne",
        "--wind-force",
        "2",
        "--wind-dir-deg",
        "0",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ports = _ready_ports(proc, 2)
        assert len(ports) == 2 and all(p > 0 for p in ports)
        c = Client(ports[0])
        hb = c.wait_heartbeat(lambda m: m.custom_mode == 4)
        assert hb is not None and hb.base_mode & 128  # --airborne: armed in GUIDED
        c.mav.param_request_read_send(1, 1, b"SIM_WIND_FORCE", -1)
        assert c.recv("PARAM_VALUE", 3.0, lambda m: m.param_id == "SIM_WIND_FORCE").param_value == 2.0
        assert c.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 5) == mavlink.MAV_RESULT_ACCEPTED
        c.close()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0
        assert "mode GUIDED -> LOITER" in err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_cli_bad_arguments_give_one_line_errors():
    bad = subprocess.run(
        [sys.executable, "-m", "sitl.cli", "--connect", "udpin:127.0.0.1:0", "--home", "1,2"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert bad.returncode == 2 and "expected LAT,LON,ALT" in bad.stderr
    key = subprocess.run(
        [sys.executable, "-m", "sitl.cli", "--connect", "udpin:127.0.0.1:0", "--signing-key", "abc"],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert key.returncode == 2 and key.stderr.strip().splitlines()[-1].startswith(
        "stwind-sitl: error: autopilot.signing_key_hex"
    )
    assert "Traceback" not in key.stderr
