"""The service around real flights against the fake ArduCopter.

Notifications while flying (lock-step), SIGTERM mid-flight on a ``run`` subprocess,
the exit mode (BRAKE, its LAND fallback, unconfirmed), and a restart mid-flight.
Wall-clock numbers here are what systemd sees (its watchdog runs on CLOCK_MONOTONIC);
the flights themselves are timed by the simulator.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
import yaml
from notify_listener import NotifyListener
from pacing import paced
from sitl_client import FAST_BOOT

from sitl.autopilot.params import PAPER_VEHICLE_AUTOPILOT
from sitl.config import load_sitl_config
from sitl.server import FakeAutopilot
from stwind_companion.app.runner import Flight
from stwind_companion.config import load_config
from stwind_companion.service import Notifier, ServiceRun
from stwind_companion.service.notify import STATUS_MAX_CHARS

MODES = {"LAND": 9, "BRAKE": 17, "LOITER": 5, "GUIDED": 4}
MDWE_RUN = """
import ctypes, runpy, sys
# What the unit's MemoryDenyWriteExecute=yes enforces: prctl(PR_SET_MDWE, REFUSE_EXEC_GAIN), Linux >= 6.3.
if ctypes.CDLL(None, use_errno=True).prctl(65, 1, 0, 0, 0) != 0:
    sys.exit("PR_SET_MDWE failed: errno %d" % ctypes.get_errno())
runpy.run_module("stwind_companion.cli", run_name="__main__", alter_sys=True)
"""
EXPECTED_STATES = ["WAITING_HEALTHY", "ENGAGING", "TAKEOFF", "TRACKING", "LANDING", "DONE"]


def companion_overrides(**sections) -> dict:
    """What the companion's config file holds: auto engage, GUID_OPTIONS set, a short hover."""
    # (at a speed-up a stall of a busy test machine counts several times in the loop latency)
    out = {
        "supervisor": {"engage": "auto"},
        "mavlink": {"set_guid_options": True},
        "mission": {"name": "hover", "hover": {"duration_s": 3.0}},
        "link": {"latency_max_s": 0.3},
    }
    for name, values in sections.items():
        out.setdefault(name, {}).update(values)
    return out


def config_for(companion: dict, **autopilot):
    """(the companion's config, the fake autopilot's) for one flight."""
    plant = load_sitl_config(overrides={"autopilot": {"boot": dict(FAST_BOOT), **PAPER_VEHICLE_AUTOPILOT, **autopilot}})
    return load_config(overrides=companion), plant


class InProcess:
    """A fake autopilot and one ServiceRun-wrapped Flight in this process."""

    def __init__(self, tmp_path, companion: dict, notify_env: dict | None = None, *, airborne=False, speedup=None):
        self.config, plant = config_for(companion)
        lockstep = speedup is None
        self.fa = FakeAutopilot(
            plant, ["udpin:127.0.0.1:0"], lockstep=lockstep, speedup=speedup, airborne=airborne
        ).start()
        self.flight = Flight(
            self.config, url=f"udpout:127.0.0.1:{self.fa.port}", log_dir=tmp_path / "logs", time_scale=speedup or 1.0
        )
        self.service = ServiceRun(self.config, self.flight, Notifier(notify_env or {}))
        self.code = None

    def fly(self) -> int:
        try:
            self.code = self.service.fly()
        finally:
            self.summary = self.flight.close()
            self.fa.stop()
        assert self.fa.error is None
        return self.code

    def states(self) -> list[str]:
        return [t[2] for t in self.flight.supervisor.outcome.transitions]

    def events(self) -> list[str]:
        with open(self.flight.folder / "events.csv", newline="") as f:
            return [row["text"] for row in csv.DictReader(f)]

    def connect(self):
        """Connect before ``fly`` (which then skips it), so a test can hook the supervisor."""
        self.flight.connect()
        return self.flight.supervisor

    def after_tracking(self, cycles: int, action) -> None:
        """Call ``action()`` once, ``cycles`` control cycles into TRACKING."""
        sup = self.connect()
        count = [0]

        def on_cycle():
            if sup.state.value == "TRACKING":
                count[0] += 1
                if count[0] == cycles:
                    action()

        sup.cycle_callbacks.append(on_cycle)


def test_notifications_in_order_and_watchdog_pings_while_flying(tmp_path):
    """READY after connect, STATUS per state, WATCHDOG at least twice per WatchdogSec, STOPPING last."""
    listener, address = NotifyListener.on_path(tmp_path)
    watchdog_s = 0.5
    run = InProcess(
        tmp_path, companion_overrides(), {"NOTIFY_SOCKET": address, "WATCHDOG_USEC": str(int(watchdog_s * 1e6))}
    )
    assert run.fly() == 0
    messages = listener.close()
    others = listener.non_watchdog()
    assert others[0].startswith("READY=1\nSTATUS=connected to udpout:127.0.0.1:")
    states = [m.removeprefix("STATUS=").split(":")[0] for m in others[1:-1]]
    assert states == EXPECTED_STATES == run.states()
    assert others[-1] == "STOPPING=1"
    ready_t = next(t for t, m in messages if m.startswith("READY=1"))
    stop_t = next(t for t, m in messages if m.startswith("STOPPING=1"))
    pings = listener.pings()
    assert pings and min(pings) >= ready_t
    gaps = [b - a for a, b in zip([ready_t, *pings], [*pings, stop_t])]
    wall_s = stop_t - ready_t
    sim_s = run.fa.firmware.time_boot_s
    print(
        f"\n{len(pings)} pings over {wall_s:.2f} s wall ({sim_s:.1f} s simulated), largest gap {max(gaps) * 1000:.0f} ms"
        f" for WatchdogSec {watchdog_s} s"
    )
    assert max(gaps) <= watchdog_s / 2  # at least two pings in every WatchdogSec window
    assert len(pings) >= 2 * wall_s / watchdog_s - 1
    assert run.summary["outcome"]["landed_disarmed"]


def hardened_companion() -> list[str]:
    """``stwind-companion`` with writable+executable memory refused, where the kernel can."""
    probe = subprocess.run([sys.executable, "-c", MDWE_RUN, "--version"], capture_output=True, text=True, timeout=60)
    if probe.returncode == 0:
        return [sys.executable, "-c", MDWE_RUN]
    print(f"\nMemoryDenyWriteExecute not emulated here ({probe.stderr.strip()[-200:]}): plain process")
    return [sys.executable, "-m", "stwind_companion.cli"]


def test_sigterm_mid_flight_requests_land_confirms_it_and_exits_0(tmp_path):
    """``stwind-companion run`` in a subprocess, as systemd starts it (NOTIFY_SOCKET, WATCHDOG_USEC,
    and MemoryDenyWriteExecute's restriction where the kernel has it); SIGTERM while TRACKING."""
    companion = companion_overrides(
        mission={"hover": {"duration_s": 120.0}}, logging={"log_dir": str(tmp_path / "logs")}
    )
    cfg_file = tmp_path / "config.yaml"
    cfg_file.write_text(yaml.safe_dump(companion))
    config, plant = config_for(companion)
    listener, address = NotifyListener.abstract()
    fa = FakeAutopilot(plant, ["udpin:127.0.0.1:0"], lockstep=True).start()
    env = dict(os.environ, NOTIFY_SOCKET=address, WATCHDOG_USEC="5000000")
    proc = subprocess.Popen(
        [*hardened_companion(), "run", "--connect", f"udpout:127.0.0.1:{fa.port}", "--config", str(cfg_file)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert listener.wait_for("STATUS=TRACKING", 60.0), listener.non_watchdog()
        t_tracking = fa.firmware.time_boot_s
        assert fa.wait_sim_time(t_tracking + 1.0)
        assert fa.firmware.mode == MODES["GUIDED"] and fa.firmware.armed
        sent_at = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
        exit_wall_s = time.monotonic() - sent_at
    finally:
        if proc.poll() is None:
            proc.kill()
        fa.stop()
    listener.close()
    assert proc.returncode == 0, err[-2000:]
    assert fa.firmware.mode == MODES["LAND"]
    result = json.loads(out.strip().splitlines()[-1])
    assert result["outcome"] == "service stopped (SIGTERM received): LAND confirmed"
    summary = json.loads(open(os.path.join(result["log_folder"], "summary.json")).read())
    assert summary["outcome"]["land_confirmed_time_s"] is not None
    others = listener.non_watchdog()
    assert others[0].startswith("READY=1")
    stopping = [m for m in others if m.startswith("STOPPING=1")]
    assert stopping == ["STOPPING=1\nSTATUS=STW stopping (SIGTERM received): LAND requested"]
    assert others.index(stopping[0]) > others.index(next(m for m in others if m.startswith("STATUS=TRACKING")))
    assert others[-2:] == [
        "STATUS=LANDING: service stopping (SIGTERM received)",
        "STATUS=DONE: service stopped (SIGTERM received): LAND confirmed",
    ]
    print(f"\nSIGTERM -> LAND confirmed -> exit 0 in {exit_wall_s:.2f} s wall")
    assert exit_wall_s < 10.0


@pytest.mark.parametrize("ekf_lost", [False, True], ids=["brake", "brake-refused-land"])
def test_exit_mode_brake_and_its_land_fallback(tmp_path, ekf_lost):
    run = InProcess(
        tmp_path, companion_overrides(mission={"hover": {"duration_s": 60.0}}, service={"exit_mode": "BRAKE"})
    )

    def stop():
        if ekf_lost:  # BRAKE needs a position estimate (ArduCopter's requires_GPS)
            fa = run.fa
            fa.call(lambda: fa.firmware.ekf.start_unhealthy_spell(fa.firmware.time_boot_s, 60.0))
        run.service.request_stop("test stop")

    run.after_tracking(50, stop)
    assert run.fly() == 0
    stop_request = run.service.stop
    assert stop_request.confirmed and stop_request.fell_back is ekf_lost
    if ekf_lost:
        assert run.fa.firmware.mode == MODES["LAND"]
        assert "LANDING" in run.states()
        assert run.summary["outcome"]["reason"] == "service stopped (test stop): LAND confirmed"
    else:
        assert run.fa.firmware.mode == MODES["BRAKE"] and run.fa.firmware.armed
        assert run.states()[-2:] == ["YIELDED", "DONE"]  # the companion stopped commanding
        assert run.summary["outcome"]["reason"] == "service stopped (test stop): BRAKE confirmed"


def test_exit_mode_not_confirmed_with_the_link_down_exits_1(tmp_path):
    run = InProcess(
        tmp_path, companion_overrides(mission={"hover": {"duration_s": 60.0}}, service={"exit_confirm_timeout_s": 1.0})
    )
    fa = run.fa
    run.after_tracking(25, lambda: fa.faults.cut_link(fa.firmware.time_boot_s, 1000.0))

    def on_state(old, new, why):
        if new.value == "LINK_LOST":
            run.service.request_stop("test stop")

    run.flight.supervisor.state_callbacks.append(on_state)
    assert run.fly() == 1
    assert run.service.stop.finished and not run.service.stop.confirmed
    assert run.summary["outcome"]["reason"] == "service stopped (test stop): LAND NOT confirmed"


@pytest.mark.parametrize("engage, policy", [("on_guided", "LAND"), ("auto", "BRAKE")])
def test_restart_in_flight_applies_the_policy_and_never_reengages(tmp_path, engage, policy):
    """Started with the vehicle armed and flying in GUIDED: policy mode, no setpoint ever."""
    run = InProcess(
        tmp_path,
        companion_overrides(supervisor={"engage": engage}, service={"on_restart_in_flight": policy}),
        airborne=True,
        speedup=paced(10.0),
    )
    fa = run.fa
    assert fa.firmware.armed and fa.firmware.mode == MODES["GUIDED"]

    def stop_when_landed():
        while fa.firmware.armed and fa.firmware.time_boot_s < 30.0:
            time.sleep(0.01)
        run.service.request_stop("test stop")

    threading.Thread(target=stop_when_landed, daemon=True).start()
    assert run.fly() == 0
    assert run.service.restart_policy_applied == policy
    assert run.flight.vehicle.setpoints_sent == 0 and fa.handler.setpoints == 0
    assert "TRACKING" not in run.states() and "ENGAGING" not in run.states()
    assert f"STW restarted in flight (GUIDED, armed): {policy} requested, not re-engaging" in run.events()
    if engage == "on_guided":
        # LAND flown to the ground by the autopilot while the companion waited for the pilot
        assert not fa.firmware.armed and fa.firmware.mode == MODES["LAND"]
        assert run.states() == ["WAITING_HEALTHY", "DONE"]
    else:
        # auto would arm and take off again: the run ends once the policy is confirmed
        assert fa.firmware.armed and fa.firmware.mode == MODES["BRAKE"]
        assert run.summary["outcome"]["reason"] == "restarted in flight: BRAKE confirmed; not re-engaging"


def test_run_refuses_to_start_with_a_key_file_others_can_read(tmp_path, capsys, monkeypatch):
    key = tmp_path / "signing.key"
    key.write_text("5a" * 32 + "\n")
    key.chmod(0o644)
    cfg = tmp_path / "config.yaml"
    cfg.write_text(
        yaml.safe_dump({"mavlink": {"signing_key_file": str(key)}, "logging": {"log_dir": str(tmp_path / "logs")}})
    )
    listener, address = NotifyListener.on_path(tmp_path)
    monkeypatch.setenv("NOTIFY_SOCKET", address)
    from stwind_companion.cli import main

    assert main(["run", "--connect", "udpout:127.0.0.1:9", "--config", str(cfg)]) == 2
    assert f"signing key {key}: readable by other users (mode 644); fix: chmod 600 {key}" in capsys.readouterr().err
    listener.close()
    (message,) = listener.non_watchdog()  # no READY: systemd sees a failed start, `systemctl status` says why
    assert message.startswith(f"STOPPING=1\nSTATUS=failed: signing key {key}: readable by other users (mode 644)")
    assert len(message.split("STATUS=")[1]) <= STATUS_MAX_CHARS
