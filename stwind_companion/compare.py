"""``stwind-companion bench --compare-autopilots``: one scenario on the fake and the real
ArduCopter SITL, side by side.

Per wind (SIM_WIND_SPD from 270 deg, full strength at any height: SIM_WIND_T 1) and per
autopilot, the companion flies ``stwind-companion run --engage auto --mission circle`` as
a user runs it, in its own process, and every figure is computed from its flight log
(``cycles.csv``, ``events.csv``: vehicle time, never the wall clock):

- steady RMSE (tracking rows from ``STEADY_AFTER_S`` on), MSE x / y over all tracking;
- force-estimate ratio: the mean force estimate over whole circle periods against
  m g tan(mean tilt), the force the mean tilt balances;
- take-off time (TAKEOFF -> TRACKING), LAND time (LAND requested -> touchdown: the
  first sample within ``TOUCHDOWN_M`` of the take-off ground), the horizontal drift over
  the landing, touchdown -> disarm;
- the wind-ramp run (``--mission hover``, SIM_WIND_SPD raised in flight by a ground
  station on a second link, as a user would from a GCS): the alarm's delay after the
  estimate crosses the alarm level, the wind speed and estimate at the alarm, the drift
  from the alarm to touchdown.

Each figure of the fake must land within ``BAND`` of the real firmware's (an absolute
tolerance only for figures that are about zero on both in calm air, and for the MSE,
whose engagement join varies from flight to flight).

The fake is ``stwind-sitl`` with a vehicle preset (default: ArduPilot SITL's 3 kg "+"
frame, ``config/vehicles/sitl-plus-3kg.yaml``) and its measured state-estimate model
(``--noise``); the real one is the ``arducopter`` binary given by ``--arducopter`` or
``$STWIND_ARDUCOPTER``, started inside a private loopback-only network namespace (the
firmware binds 0.0.0.0). Progress goes to the log (stderr), the table to stdout.
"""

from __future__ import annotations

import contextlib
import csv
import json
import logging
import math
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from stwind_companion import frames

log = logging.getLogger(__name__)

CIRCLE_PERIOD_S = 20.0
STEADY_AFTER_S = 15.0
"""Tracking rows from this long after the start of the circle make the steady window."""

PRESET = Path(__file__).resolve().parent.parent / "config" / "vehicles" / "sitl-plus-3kg.yaml"
WIND_FROM_DEG = 270.0
AUTOPILOTS = ("fake", "real")
BAND = 0.30
"""The fake must land within this fraction of the real firmware on every figure."""

SITL_WIND_PARAMS = {"SIM_WIND_T": 1}
"""Full wind strength at any height (SITL's default square-law profile, SIM_WIND_T 0,
weakens it near the ground), set on both autopilots."""
FORCE_FLOOR_N = 1.0
"""Below this tilt-balance force the force-estimate ratio is noise over noise (calm air):
it is not reported; the mean estimate itself is compared instead."""

RAMP_FROM_M_S, RAMP_TO_M_S, RAMP_RATE_M_S2 = 6.0, 12.0, 0.1
RAMP_ARM_HEIGHT_M, RAMP_START_S = 1.8, 5.0
RAMP_LAYERS = (
    # 62 % / 72 % of what LAND holds at ANGLE_MAX 30 deg, m g tan(30 deg) = 17.0 N
    {"alarm": {"warn_force_n": 10.54, "alarm_force_n": 12.24}},
    {"mission": {"hover": {"duration_s": 200.0}}},
)
"""The wind-ramp run: hover while SIM_WIND_SPD rises past the alarm level (the companion's
config on top of ``COMPANION_3KG``)."""

COMPANION_3KG = {
    "vehicle": {"mass_kg": 3.0},
    "limits": {"thrust_min_n": 2.0, "thrust_max_n": 54.0},
    # above any case flown here: the circle is flown to the end at 9.2 m/s (14.4 N)
    "alarm": {"warn_force_n": 20.0, "alarm_force_n": 25.0},
    "mavlink": {"set_guid_options": True},
    # at speed-up 5 a stall of a busy machine counts five times in vehicle time (the
    # loop itself measures 2-6 ms)
    "link": {"latency_max_s": 0.3},
}
"""The companion's config for SITL's 3 kg "+" frame, the same on both autopilots."""


# --- figures from a flight log ---------------------------------------------------------


@dataclass
class TrackingFigures:
    mse_x_m2: float
    mse_y_m2: float
    rmse_steady_m: float
    max_error_m: float
    mean_wind_estimate_n: float
    tilt_balance_force_n: float
    mean_tilt_deg: float

    @property
    def force_ratio(self) -> float:
        """Mean force estimate / the force the mean tilt balances."""
        return self.mean_wind_estimate_n / self.tilt_balance_force_n if self.tilt_balance_force_n > 0 else math.nan


def tracking_figures(c: dict[str, np.ndarray], mass_kg: float) -> TrackingFigures:
    """The paper-circle figures over the TRACKING rows of a flight log.

    The steady window is from ``STEADY_AFTER_S`` to the end; the wind comparison averages
    over whole circle periods inside it (the tilt the circle itself needs averages out):
    mean of the estimate's vector vs m g tan(tilt) of the mean tilt vector.
    """
    tracking = c["state"] == "TRACKING"
    t = c["time_s"][tracking]
    t = t - t[0]
    ex = (c["x_m"] - c["ref_x_m"])[tracking]
    ey = (c["y_m"] - c["ref_y_m"])[tracking]
    err = np.hypot(ex, ey)
    steady = t >= STEADY_AFTER_S
    periods = math.floor((t[-1] - STEADY_AFTER_S) / CIRCLE_PERIOD_S)
    if periods < 1:
        raise ValueError(f"only {t[-1]:.1f} s of tracking: no whole circle period after {STEADY_AFTER_S:g} s")
    whole = steady & (t < STEADY_AFTER_S + periods * CIRCLE_PERIOD_S)
    fx = np.mean(c["wind_fx_n"][tracking][whole])
    fy = np.mean(c["wind_fy_n"][tracking][whole])
    # tilt of the thrust vector from the measured attitude (NED, R e3)
    roll, pitch, yaw = (c[k][tracking][whole] for k in ("roll_rad", "pitch_rad", "yaw_rad"))
    zx = np.cos(roll) * np.sin(pitch) * np.cos(yaw) + np.sin(roll) * np.sin(yaw)
    zy = np.cos(roll) * np.sin(pitch) * np.sin(yaw) - np.sin(roll) * np.cos(yaw)
    zz = np.cos(roll) * np.cos(pitch)
    mean_tilt = math.atan2(math.hypot(np.mean(zx), np.mean(zy)), np.mean(zz))
    return TrackingFigures(
        mse_x_m2=float(np.mean(ex**2)),
        mse_y_m2=float(np.mean(ey**2)),
        rmse_steady_m=float(np.sqrt(np.mean(err[steady] ** 2))),
        max_error_m=float(err.max()),
        mean_wind_estimate_n=math.hypot(fx, fy),
        tilt_balance_force_n=mass_kg * frames.GRAVITY_M_S2 * math.tan(mean_tilt),
        mean_tilt_deg=math.degrees(mean_tilt),
    )


@dataclass
class FlightFigures:
    """What the comparison reports for one flight (None: the flight never got there)."""

    rmse_steady_m: float
    mse_x_m2: float
    mse_y_m2: float
    force_ratio: float | None
    wind_estimate_n: float
    mean_tilt_deg: float
    takeoff_s: float | None
    land_s: float | None
    land_drift_m: float | None
    touchdown_to_disarm_s: float | None


def _transition_time(events: list[dict], prefix: str) -> float | None:
    for e in events:
        if e["kind"] == "state" and e["text"].startswith(prefix) and e["time_s"]:
            return float(e["time_s"])
    return None


TOUCHDOWN_M = 0.05
"""The vehicle is down at the first sample within this height of its take-off ground."""


def _touchdown_time(c: dict[str, np.ndarray], after_s: float | None) -> float | None:
    """The first sample after ``after_s`` within ``TOUCHDOWN_M`` of the take-off ground
    (the height of the first armed sample). Not the companion's own touchdown event: that
    also waits for the vertical speed to settle, which takes longer on the real SITL's
    estimate (0.3-0.8 s) than on the fake's and would blur the touchdown -> disarm time."""
    if after_s is None:
        return None
    armed = np.flatnonzero(c["armed"] > 0.5)
    if not armed.size:
        return None
    ground_z = c["z_m"][armed[0]]
    down = np.flatnonzero((c["time_s"] >= after_s) & (c["z_m"] >= ground_z - TOUCHDOWN_M))
    return float(c["time_s"][down[0]]) if down.size else None


def flight_figures(flight_dir: Path, mass_kg: float) -> FlightFigures:
    """The comparison's figures from one flight folder (``cycles.csv``, ``events.csv``)."""
    from stwind_companion.app.flightlog import read_cycles

    c = {k: np.asarray(v) for k, v in read_cycles(flight_dir).items()}
    with open(flight_dir / "events.csv", newline="") as f:
        events = list(csv.DictReader(f))
    tr = tracking_figures(c, mass_kg)
    t_takeoff = _transition_time(events, "ENGAGING -> TAKEOFF")
    t_tracking = _transition_time(events, "TAKEOFF -> TRACKING")
    t_landing = _transition_time(events, "TRACKING -> LANDING")
    touchdown = _touchdown_time(c, t_landing)
    done = _transition_time(events, "LANDING -> DONE: landed and disarmed")
    drift = None
    if t_landing is not None and touchdown is not None:
        t = c["time_s"]
        i0, i1 = int(np.searchsorted(t, t_landing)), int(np.searchsorted(t, touchdown))
        i1 = min(i1, len(t) - 1)
        drift = float(math.hypot(c["x_m"][i1] - c["x_m"][i0], c["y_m"][i1] - c["y_m"][i0]))
    return FlightFigures(
        rmse_steady_m=tr.rmse_steady_m,
        mse_x_m2=tr.mse_x_m2,
        mse_y_m2=tr.mse_y_m2,
        force_ratio=tr.force_ratio if tr.tilt_balance_force_n >= FORCE_FLOOR_N else None,
        wind_estimate_n=tr.mean_wind_estimate_n,
        mean_tilt_deg=tr.mean_tilt_deg,
        takeoff_s=None if t_takeoff is None or t_tracking is None else t_tracking - t_takeoff,
        land_s=None if t_landing is None or touchdown is None else touchdown - t_landing,
        land_drift_m=drift,
        touchdown_to_disarm_s=None if touchdown is None or done is None else done - touchdown,
    )


@dataclass
class RampFigures:
    """The wind-ramp run: the alarm's delay after the estimate crosses the alarm level
    (the start of the last uninterrupted run above it), the SIM_WIND_SPD set at the
    alarm and the estimate then, the horizontal drift from the alarm to touchdown."""

    alarm_delay_s: float | None
    alarm_wind_m_s: float | None
    alarm_estimate_n: float | None
    alarm_land_drift_m: float | None


def ramp_figures(flight_dir: Path, ramp: WindRamp) -> RampFigures:
    from stwind_companion.app.flightlog import read_cycles

    c = {k: np.asarray(v) for k, v in read_cycles(flight_dir).items()}
    with open(flight_dir / "events.csv", newline="") as f:
        texts = [(float(e["time_s"]), e["text"]) for e in csv.DictReader(f) if e["time_s"]]
    alarm_t = next((t for t, x in texts if x.startswith("WIND ALARM")), None)
    if alarm_t is None:
        return RampFigures(None, None, None, None)
    level = RAMP_LAYERS[0]["alarm"]["alarm_force_n"]
    t = c["time_s"]
    below = np.flatnonzero((c["wind_n"] <= level) & (t < alarm_t))
    crossing_t = float(t[below[-1] + 1]) if below.size else math.nan
    at_alarm = int(np.searchsorted(t, alarm_t))
    touchdown = _touchdown_time(c, alarm_t)
    drift = None
    if touchdown is not None:
        i1 = min(int(np.searchsorted(t, touchdown)), len(t) - 1)
        drift = float(math.hypot(c["x_m"][i1] - c["x_m"][at_alarm], c["y_m"][i1] - c["y_m"][at_alarm]))
    return RampFigures(alarm_t - crossing_t, ramp.speed_at(alarm_t), float(c["wind_n"][at_alarm]), drift)


# --- flying ----------------------------------------------------------------------------


def write_companion_config(folder: Path, *layers: dict) -> Path:
    """``folder/companion.yaml`` merging ``layers`` section by section (later wins)."""
    merged: dict = {}
    for layer in layers:
        for section, values in layer.items():
            merged.setdefault(section, {}).update(values)
    path = folder / "companion.yaml"
    path.write_text(yaml.safe_dump(merged))
    return path


def _companion_config(folder: Path, mass_kg: float, *layers: dict) -> Path:
    return write_companion_config(folder, COMPANION_3KG, {"vehicle": {"mass_kg": mass_kg}}, *layers)


def _ground_station(url: str, timeout_s: float = 20.0):
    """A plain MAVLink ground station (sysid 255) on ``url``, retried until it connects."""
    from pymavlink import mavutil

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return mavutil.mavlink_connection(url, source_system=255, source_component=190, autoreconnect=False)
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def _set_param(gcs, name: str, value: float, timeout_s: float = 10.0) -> None:
    """PARAM_SET until the autopilot echoes the value (PARAM_VALUE)."""
    from pymavlink import mavutil

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        gcs.mav.param_set_send(1, 1, name.encode(), value, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        msg = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=1.0)
        while msg is not None:
            if msg.param_id == name and abs(msg.param_value - value) < 1e-3:
                return
            msg = gcs.recv_match(type="PARAM_VALUE", blocking=False)
    raise RuntimeError(f"{name} = {value:g} not acknowledged")


class WindRamp:
    """The ground station's ramp: from ``RAMP_START_S`` after the vehicle first climbs past
    ``RAMP_ARM_HEIGHT_M``, SIM_WIND_SPD rises from ``RAMP_FROM_M_S`` by ``RAMP_RATE_M_S2``
    (in steps of 0.1 m/s) up to ``RAMP_TO_M_S``; ``history`` is (vehicle time, speed set)."""

    def __init__(self) -> None:
        self.start_s: float | None = None
        self.speed_m_s = RAMP_FROM_M_S
        self.history: list[tuple[float, float]] = []

    def __call__(self, gcs, t: float, msg) -> None:
        from pymavlink import mavutil

        if self.start_s is None:
            if msg.relative_alt > 1000.0 * RAMP_ARM_HEIGHT_M:
                self.start_s = t + RAMP_START_S
            return
        speed = min(RAMP_TO_M_S, RAMP_FROM_M_S + RAMP_RATE_M_S2 * (t - self.start_s))
        if t >= self.start_s and speed >= self.speed_m_s + 0.1 - 1e-9:
            self.speed_m_s = speed
            gcs.mav.param_set_send(1, 1, b"SIM_WIND_SPD", speed, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
            self.history.append((t, speed))

    def speed_at(self, t: float) -> float:
        """SIM_WIND_SPD as last set at vehicle time ``t``."""
        speed = RAMP_FROM_M_S
        for t_set, s in self.history:
            if t_set <= t:
                speed = s
        return speed


def fly_companion(
    workdir: Path,
    urls: tuple[str, str],
    mass_kg: float,
    speedup: float,
    timeout_s: float,
    mission: str = "circle",
    layers: tuple = (),
    pilot=None,
) -> Path:
    """``stwind-companion run --engage auto --mission NAME`` on ``urls[0]`` while a ground
    station on ``urls[1]`` calls ``pilot(gcs, t, GLOBAL_POSITION_INT)`` (t: vehicle s);
    the companion's flight folder."""
    from pymavlink import mavutil

    log_dir = workdir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    cmd = [
        sys.executable,
        "-m",
        "stwind_companion.cli",
        "run",
        "--connect",
        urls[0],
        "--config",
        str(_companion_config(workdir, mass_kg, *layers)),
        "--log-dir",
        str(log_dir),
        "--time-scale",
        f"{speedup:g}",
        "--engage",
        "auto",
        "--mission",
        mission,
    ]
    out = workdir / "companion.out"
    deadline = time.monotonic() + timeout_s
    with open(out, "wb") as f:
        proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    try:
        if pilot is not None:
            gcs = _ground_station(urls[1])
            position = mavutil.mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
            while proc.poll() is None and time.monotonic() < deadline:
                msg = gcs.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=2.0)
                if msg is None:
                    gcs.mav.command_long_send(
                        1, 1, mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, position, 1e5, 0, 0, 0, 0, 0
                    )
                    continue
                pilot(gcs, msg.time_boot_ms / 1000.0, msg)
            gcs.close()
        proc.wait(max(1.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        pass
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    folders = sorted(p for p in log_dir.iterdir() if p.is_dir())
    if not folders:
        raise RuntimeError(
            f"companion left no flight log (exit {proc.returncode}): {out.read_text(errors='replace')[-1500:]}"
        )
    return folders[-1]


@contextlib.contextmanager
def fake_autopilot(workdir: Path, wind_m_s: float, preset: Path, speedup: float, seed: int):
    """``stwind-sitl`` with ``preset`` and its state-estimate model, two links (companion,
    ground station), SIM_WIND_T 1 set over the second as on the real one; yields the URLs."""
    cmd = [
        sys.executable,
        "-m",
        "sitl.cli",
        "--config",
        str(preset),
        "--connect",
        "tcpin:127.0.0.1:0",
        "--connect",
        "tcpin:127.0.0.1:0",
        "--speedup",
        f"{speedup:g}",
        "--wind-speed",
        f"{wind_m_s:g}",
        "--wind-from-deg",
        f"{WIND_FROM_DEG:g}",
        "--noise",
        "--seed",
        str(seed),
    ]
    err = open(workdir / "sitl.out", "wb")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, stdin=subprocess.DEVNULL, text=True)
    try:
        ports = []
        for _ in range(2):
            line = proc.stdout.readline()
            match = re.search(r"port (\d+)", line)
            if match is None:
                raise RuntimeError(f"stwind-sitl did not start: {line!r}")
            ports.append(match.group(1))
        urls = tuple(f"tcp:127.0.0.1:{port}" for port in ports)
        gcs = _ground_station(urls[1])
        for name, value in SITL_WIND_PARAMS.items():
            _set_param(gcs, name, value)
        gcs.close()
        yield urls
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
        err.close()


@contextlib.contextmanager
def real_autopilot(workdir: Path, wind_m_s: float, binary: Path, speedup: float):
    """The real firmware in a private network namespace of its own; yields SERIAL0/1 URLs."""
    from sitl.ardupilot import ArduCopterSitl, private_network_namespace

    params = {"GUID_OPTIONS": 8, "SIM_WIND_SPD": wind_m_s, "SIM_WIND_DIR": WIND_FROM_DEG, **SITL_WIND_PARAMS}
    with private_network_namespace():
        sitl = ArduCopterSitl(binary, workdir / "sitl", params, speedup=speedup)
        sitl.start()
        try:
            yield sitl.url(0), sitl.url(1)
        finally:
            sitl.stop()


def _autopilot(ap: str, folder: Path, wind_m_s: float, binary: Path | None, preset: Path, speedup: float, seed: int):
    if ap == "fake":
        return fake_autopilot(folder, wind_m_s, preset, speedup, seed)
    return real_autopilot(folder, wind_m_s, binary, speedup)


def compare(
    winds: list[float],
    binary: Path | None,
    preset: Path = PRESET,
    speedup: float = 5.0,
    seed: int = 1,
    workdir: Path | None = None,
    timeout_s: float = 300.0,
    autopilots=AUTOPILOTS,
    ramp: bool = True,
) -> dict:
    """{"winds": {wind: {autopilot: FlightFigures as dict, "fake_over_real": ratios}},
    "ramp": {autopilot: RampFigures as dict, ...}} (the ramp run only with ``ramp``)."""
    root = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="stwind-compare-"))
    results: dict = {"workdir": str(root), "winds": {}}
    mass = 3.0
    for wind in winds:
        row = {}
        for ap in autopilots:
            folder = root / f"{ap}-{wind:g}"
            folder.mkdir(parents=True, exist_ok=True)
            log.info("%s autopilot, wind %g m/s from %g deg: flying (%s)", ap, wind, WIND_FROM_DEG, folder)
            with _autopilot(ap, folder, wind, binary, preset, speedup, seed) as urls:
                flight = fly_companion(folder, urls, mass, speedup, timeout_s)
            row[ap] = asdict(flight_figures(flight, mass))
            log.info("%s, %g m/s: %s", ap, wind, row[ap])
        _add_ratios(row)
        results["winds"][f"{wind:g}"] = row
    if ramp:
        row = {}
        for ap in autopilots:
            folder = root / f"{ap}-ramp"
            folder.mkdir(parents=True, exist_ok=True)
            log.info("%s autopilot, wind ramp %g -> %g m/s: flying (%s)", ap, RAMP_FROM_M_S, RAMP_TO_M_S, folder)
            pilot = WindRamp()
            with _autopilot(ap, folder, RAMP_FROM_M_S, binary, preset, speedup, seed) as urls:
                flight = fly_companion(folder, urls, mass, speedup, timeout_s, "hover", RAMP_LAYERS, pilot)
            row[ap] = asdict(ramp_figures(flight, pilot))
            log.info("%s, ramp: %s", ap, row[ap])
        _add_ratios(row)
        results["ramp"] = row
    return results


def _add_ratios(row: dict) -> None:
    if "fake" in row and "real" in row:
        row["fake_over_real"] = {k: _ratio(row["fake"][k], row["real"][k]) for k in row["fake"]}


def _ratio(a, b):
    if a is None or b is None or b == 0:
        return None
    return a / b


FIGURES = (
    # key, label, table scale, absolute tolerance (where the relative band means nothing:
    # figures that are ~0 on both in calm air)
    ("rmse_steady_m", "steady RMSE cm", 100.0, 0.0),
    # MSE over the whole circle is ~1-2 cm^2 and carries the engagement join, which moves
    # it by ~0.3 cm^2 from flight to flight on the real firmware (MSE x at 5 m/s: 1.7-2.0
    # cm^2 over this project's flights): 0.8 cm^2 either way; the steady RMSE keeps 30 %
    ("mse_x_m2", "MSE x cm^2", 1e4, 0.00008),
    ("mse_y_m2", "MSE y cm^2", 1e4, 0.00008),
    ("force_ratio", "force est / m g tan", 1.0, 0.0),
    ("wind_estimate_n", "force estimate N", 1.0, 0.3),
    ("mean_tilt_deg", "mean tilt deg", 1.0, 0.5),
    ("takeoff_s", "take-off s", 1.0, 0.0),
    ("land_s", "LAND s", 1.0, 0.0),
    # the drifts also get 10 cm: the hand-over transient and the estimate's wander move a
    # landing by a few cm either way, and what the figure tells (LAND holds or is blown
    # away) is metres
    ("land_drift_m", "LAND drift cm", 100.0, 0.1),
    ("touchdown_to_disarm_s", "touchdown->disarm s", 1.0, 0.0),
)
RAMP_FIGURES = (
    ("alarm_delay_s", "alarm delay s", 1.0, 0.0),
    ("alarm_wind_m_s", "SIM_WIND_SPD at alarm", 1.0, 0.0),
    ("alarm_estimate_n", "estimate at alarm N", 1.0, 0.0),
    ("alarm_land_drift_m", "alarm->touchdown cm", 100.0, 0.1),
)


def within_band(fake: float, real: float, tolerance: float = 0.0) -> bool:
    """The fake within ``BAND`` of the real firmware's figure (or ``tolerance`` of it)."""
    return abs(fake - real) <= max(BAND * abs(real), tolerance)


def _table_rows(lines: list[str], row: dict, figures) -> None:
    lines.append(f"  {'figure':<22}{'fake':>10}{'real':>10}{'fake/real':>11}")
    for key, label, scale, _ in figures:
        cells = []
        for ap in AUTOPILOTS:
            v = row.get(ap, {}).get(key)
            cells.append(f"{v * scale:>10.3f}" if v is not None else f"{'-':>10}")
        r = row.get("fake_over_real", {}).get(key)
        cells.append(f"{r:>11.2f}" if r is not None else f"{'-':>11}")
        lines.append(f"  {label:<22}" + "".join(cells))


def format_table(results: dict) -> str:
    lines = []
    for wind, row in results["winds"].items():
        lines.append(f"wind {wind} m/s from {WIND_FROM_DEG:g} deg")
        _table_rows(lines, row, FIGURES)
    if "ramp" in results:
        lines.append(
            f"wind ramp {RAMP_FROM_M_S:g} -> {RAMP_TO_M_S:g} m/s at {RAMP_RATE_M_S2:g} m/s per s, alarm at "
            f"{RAMP_LAYERS[0]['alarm']['alarm_force_n']:g} N"
        )
        _table_rows(lines, results["ramp"], RAMP_FIGURES)
    return "\n".join(lines)


def main(args) -> int:
    from sitl.ardupilot import SitlUnavailable, find_arducopter

    winds = [float(w) for w in args.winds.split(",")]
    try:
        binary = find_arducopter(args.arducopter)
    except SitlUnavailable as exc:
        print(f"stwind-companion bench: error: {exc}", file=sys.stderr)
        return 2
    results = compare(winds, binary, Path(args.preset), speedup=args.speedup, seed=args.seed)
    if args.json:
        json.dump(results, sys.stdout, indent=2)
        print()
    else:
        print(format_table(results))
    return 0
