"""Flying the companion against the real ArduCopter SITL: the pieces the real-firmware
tests share (the ``real_sitl`` fixture in ``conftest.py`` starts the firmware).

The companion runs as a user runs it, ``stwind-companion run`` in its own process on
SITL's SERIAL0 (whose connection starts SITL's clock); the tests' ground station talks on
SERIAL1. Every figure is computed from the companion's flight log (``cycles.csv``, vehicle
time) and SITL's own telemetry, never from the wall clock.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymavlink import mavutil
from sitl_client import Client

from stwind_companion.app.flightlog import read_cycles
from stwind_companion.compare import TrackingFigures, tracking_figures  # noqa: F401  (the tests' figures)
from stwind_companion.compare import write_companion_config as write_config  # noqa: F401

GRAVITY = 9.80665
SITL_MASS_KG = 3.0
"""ArduPilot SITL's default multicopter model (``SIM_Frame.cpp``: mass 3.0 kg)."""

SITL_PARAMS = {"GUID_OPTIONS": 8, "SIM_WIND_DIR": 270, "SIM_WIND_T": 1}
"""Every real-firmware flight: thrust as thrust, wind from the west at full strength at
any height (SIM_WIND_T 1; the default square-law profile weakens it near the ground)."""

COMPANION_3KG = {
    "vehicle": {"mass_kg": SITL_MASS_KG},
    # At speed-up 5 a stall of the busy test machine counts five times in vehicle time
    # (the loop measures 6 ms at 5x, 2 ms at 1x): the latency guard is tested on the fake.
    "link": {"latency_max_s": 0.3},
}
"""The companion's config for SITL's 3 kg "+" frame: a user's minimal profile, the mass
only (thrust limits and alarm levels follow from it and the autopilot's ANGLE_MAX)."""

COMPANION_COMPONENT = 191
"""The companion's MAVLink component id (mavlink.source_component's default)."""
EKF_READY_TEXT = "EKF3 IMU0 is using GPS"
CIRCLE_PERIOD_S = 20.0
STEADY_AFTER_S = 15.0


def ground_station(sitl, serial: int = 1, timeout_s: float = 10.0) -> Client:
    """A ground station on ``serial`` of ``sitl`` (retries until SITL accepts it)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return Client(sitl.url(serial))
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


@dataclass
class CompanionRun:
    """One ``stwind-companion run`` process and what it left behind."""

    process: subprocess.Popen
    log_dir: Path
    stdout_path: Path
    returncode: int | None = None
    summary: dict = field(default_factory=dict)

    def wait(self, timeout_s: float) -> int:
        self.returncode = self.process.wait(timeout=timeout_s)
        lines = [ln for ln in self.stdout_path.read_text().splitlines() if ln.startswith("{")]
        self.summary = json.loads(lines[-1]) if lines else {}
        return self.returncode

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(10)

    @property
    def output(self) -> str:
        return self.stdout_path.read_text(errors="replace")

    def flight_dir(self) -> Path:
        folders = sorted(p for p in self.log_dir.iterdir() if p.is_dir())
        assert folders, f"no flight folder in {self.log_dir}: {self.output[-2000:]}"
        return folders[-1]

    def cycles(self) -> dict[str, np.ndarray]:
        """The flight's ``cycles.csv`` as numpy columns (vehicle time ``time_s``)."""
        return {k: np.asarray(v) for k, v in read_cycles(self.flight_dir()).items()}

    def tlog(self) -> list[tuple[str, object]]:
        """(direction, message) in the order the companion logged them: 'in' or 'out'."""
        conn = mavutil.mavlink_connection(str(self.flight_dir() / "flight.tlog"), dialect="ardupilotmega")
        out = []
        while (m := conn.recv_match()) is not None:
            out.append(("out" if m.get_srcComponent() == COMPANION_COMPONENT else "in", m))
        return out

    def events(self) -> list[dict]:
        with open(self.flight_dir() / "events.csv", newline="") as f:
            return list(csv.DictReader(f))


def start_companion(workdir: Path, url: str, config: Path, *args: str, speedup: float) -> CompanionRun:
    """``stwind-companion run --connect URL`` with its log folder and output under ``workdir``."""
    log_dir = workdir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    out = workdir / "companion.out"
    cmd = [
        sys.executable,
        "-m",
        "stwind_companion.cli",
        "run",
        "--connect",
        url,
        "--config",
        str(config),
        "--log-dir",
        str(log_dir),
        "--time-scale",
        f"{speedup:g}",
        *args,
    ]
    with open(out, "wb") as f:
        proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    return CompanionRun(proc, log_dir, out)


@dataclass
class EngagementFigures:
    """The seam at the switch to TRACKING, from a flight's cycles: commanded tilt (deg)
    and thrust (fraction of the weight) over the first ``window_s`` of tracking, the
    largest commanded tilt once steady, and the largest tracking error of the flight."""

    max_tilt_deg: float
    steady_max_tilt_deg: float
    thrust_min_weight: float
    thrust_max_weight: float
    max_error_m: float


def commanded_tilt_deg(c: dict[str, np.ndarray]) -> np.ndarray:
    return np.degrees(np.arccos(np.cos(c["cmd_roll_rad"]) * np.cos(c["cmd_pitch_rad"])))


def engagement_figures(
    c: dict[str, np.ndarray], mass_kg: float, start_s: float | None = None, window_s: float = 5.0
) -> EngagementFigures:
    """``start_s``: vehicle time the seam starts (default: the first TRACKING row)."""
    tracking = c["state"] == "TRACKING"
    t = c["time_s"]
    t0 = t[tracking][0] if start_s is None else start_s
    first = tracking & (t >= t0) & (t < t0 + window_s)
    steady = tracking & (t >= t[tracking][0] + STEADY_AFTER_S)
    tilt = commanded_tilt_deg(c)
    thrust = c["cmd_thrust_n"] / (mass_kg * GRAVITY)
    err = np.hypot(c["x_m"] - c["ref_x_m"], c["y_m"] - c["ref_y_m"])[tracking]
    return EngagementFigures(
        float(np.nanmax(tilt[first])),
        float(np.nanmax(tilt[steady])) if steady.any() else math.nan,
        float(np.nanmin(thrust[first])),
        float(np.nanmax(thrust[first])),
        float(np.nanmax(err)),
    )
