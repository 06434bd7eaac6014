"""Per-flight log folder: raw .tlog, per-cycle CSV table, events, summary.

``LOG_DIR/YYYYmmdd-HHMMSS/`` holds ``flight.tlog`` (written by the MAVLink link, both
directions), ``cycles.csv`` (one row per accepted telemetry sample: state, reference,
command, wind estimate, alarm level; the columns are :data:`COLUMNS`), ``events.csv``
(state changes, alarms, autopilot texts) and ``summary.json`` at the end.
``stwind-companion plot LOG_DIR`` reads them back.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import time
from pathlib import Path

log = logging.getLogger(__name__)

COLUMNS = (
    "time_s",
    "state",
    "mode",
    "armed",
    "commanding",
    "x_m",
    "y_m",
    "z_m",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "ref_x_m",
    "ref_y_m",
    "ref_z_m",
    "ref_vx_m_s",
    "ref_vy_m_s",
    "ref_vz_m_s",
    "cmd_roll_rad",
    "cmd_pitch_rad",
    "cmd_yaw_rad",
    "cmd_thrust_n",
    "cmd_thrust_normalized",
    "wind_fx_n",
    "wind_fy_n",
    "wind_n",
    "ctl_wind_fx_n",
    "ctl_wind_fy_n",
    "alarm_level",
    "thrust_scale",
    "true_wind_fx_n",
    "true_wind_fy_n",
)


def new_flight_dir(log_dir: str | Path) -> Path:
    """A fresh folder under ``log_dir`` named by the local start time."""
    base = Path(log_dir)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for n in range(1000):
        path = base / (stamp if n == 0 else f"{stamp}-{n}")
        try:
            path.mkdir(parents=True, exist_ok=False)
            return path
        except FileExistsError:
            continue
    raise OSError(f"cannot create a flight folder in {base}")


def _fmt(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


class FlightLog:
    """Writers for one flight folder; ``csv_enabled`` false keeps only events and summary."""

    def __init__(self, folder: Path, csv_enabled: bool = True):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._cycles = open(self.folder / "cycles.csv", "w", newline="") if csv_enabled else None
        self._writer = csv.writer(self._cycles) if self._cycles else None
        if self._writer:
            self._writer.writerow(COLUMNS)
        self._events = open(self.folder / "events.csv", "w", newline="")
        self._event_writer = csv.writer(self._events)
        self._event_writer.writerow(("time_s", "kind", "text"))

    @property
    def tlog_path(self) -> Path:
        return self.folder / "flight.tlog"

    def row(self, values: dict) -> None:
        if self._writer:
            self._writer.writerow([_fmt(values.get(c)) for c in COLUMNS])

    def event(self, time_s: float | None, kind: str, text: str) -> None:
        self._event_writer.writerow((_fmt(time_s), kind, text))
        self._events.flush()

    def write_summary(self, summary: dict) -> Path:
        path = self.folder / "summary.json"
        path.write_text(json.dumps(summary, indent=2, sort_keys=True, default=_json_default) + "\n")
        return path

    def close(self) -> None:
        for f in (self._cycles, self._events):
            if f is not None and not f.closed:
                f.close()


def _json_default(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return str(value)


def read_cycles(folder: str | Path) -> dict[str, list]:
    """``cycles.csv`` as columns: floats (NaN for blanks) except ``state`` and ``mode``."""
    path = Path(folder) / "cycles.csv"
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
    except OSError as exc:
        raise FileNotFoundError(f"{path}: cannot read the flight table: {exc.strerror or exc}") from None
    out: dict[str, list] = {c: [] for c in COLUMNS}
    for r in rows:
        for c in COLUMNS:
            v = r.get(c, "")
            if c in ("state", "mode"):
                out[c].append(v)
            else:
                out[c].append(float(v) if v not in ("", None) else math.nan)
    return out
