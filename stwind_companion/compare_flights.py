"""Flying the autopilot comparison: the companion as a user runs it, in its own process,
against the fake (``stwind-sitl``) or the real ArduCopter SITL, and a ground station on a
second link that sets the wind (SITL's SIM_WIND_* parameters) as one would from a GCS."""

from __future__ import annotations

import contextlib
import re
import subprocess
import sys
import time
from pathlib import Path

import yaml

PRESET = Path(__file__).resolve().parent.parent / "config" / "vehicles" / "sitl-plus-3kg.yaml"
WIND_FROM_DEG = 270.0
AUTOPILOTS = ("fake", "real")

SITL_WIND_PARAMS = {"SIM_WIND_T": 1}
"""Full wind strength at any height (SITL's default square-law profile, SIM_WIND_T 0,
weakens it near the ground), set on both autopilots."""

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


def autopilot(ap: str, folder: Path, wind_m_s: float, binary: Path | None, preset: Path, speedup: float, seed: int):
    if ap == "fake":
        return fake_autopilot(folder, wind_m_s, preset, speedup, seed)
    return real_autopilot(folder, wind_m_s, binary, speedup)
