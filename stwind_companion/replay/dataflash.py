"""ArduPilot DataFlash logs (.BIN) -> :class:`FlightLog`, through pymavlink's DFReader.

Channels, all stamped with the message's own TimeUS:

- velocity: XKF1 (EKF3) or NKF1 (EKF2) VN/VE/VD of the lowest core index logged; else
  POS (lat/lon -> NED about the first fix, velocity by central differences, noisier);
- attitude: ATT Roll/Pitch/Yaw (deg);
- thrust: CTUN ThO / ThH (see :mod:`.motors`: ThO is linearized and already boosted), the
  hover throttle per sample from CTUN.ThH, else as :func:`.series.hover_throttle` says;
- mode from MODE, armed from ARM / EV (10 armed, 11 disarmed), flying from the land
  detector's events (EV 28 NOT_LANDED, 18 LAND_COMPLETE).

Damage: the fast message index of DFReader stops at the first unknown message type, so
when it does not reach the end of the file the log is read again sequentially, which
resynchronises past bad bytes; a log that ends inside a message is reported truncated.
Either way the replay uses what could be read, with a warning.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np
from pymavlink import DFReader, mavutil

from stwind_companion import frames
from stwind_companion.replay.capture import captured_output
from stwind_companion.replay.series import (
    MAX_SPEED_M_S,
    Channel,
    FlightLog,
    LogError,
    StepSignal,
    hover_throttle,
    make_channel,
)

log = logging.getLogger(__name__)

WANTED = ("ATT", "CTUN", "XKF1", "NKF1", "POS", "MODE", "ARM", "EV", "PARM")
EV_ARMED, EV_DISARMED, EV_LAND_COMPLETE, EV_NOT_LANDED = 10, 11, 18, 28
TAIL_GARBAGE_BYTES = 528
"""DFReader's own allowance for padding at the end of a log."""


def read_dataflash(path: Path, replay_config) -> FlightLog:
    records, warnings = read_records(path)
    return flight_from_records(path, records, replay_config, warnings)


def read_records(path: Path) -> tuple[dict[str, list], list[str]]:
    """Messages of the WANTED types, in log order, and the reading warnings."""
    records: dict[str, list] = {name: [] for name in WANTED}
    warnings: list[str] = []
    printed: list[str] = []
    with captured_output(printed):
        try:
            reader = DFReader.DFReader_binary(str(path))
        except Exception as exc:  # noqa: BLE001 - pymavlink raises anything on a non-log
            raise LogError(f"{path}: not a readable DataFlash log ({type(exc).__name__}: {exc})") from exc
        indexed_end = _indexed_end(reader)
        try:
            if reader.data_len - indexed_end > TAIL_GARBAGE_BYTES:
                warnings.append(
                    f"corrupt data at byte {indexed_end} of {reader.data_len}: the message index stops there;"
                    " read sequentially, skipping bad bytes"
                )
                _read_sequential(reader, records)
            else:
                _read_indexed(reader, records)
        except Exception as exc:  # noqa: BLE001 - a damaged log may break the parser anywhere
            log.debug("DataFlash parse stopped", exc_info=True)
            warnings.append(
                f"reading stopped at byte {reader.offset} of {reader.data_len} ({type(exc).__name__}: {exc}); using what was read"
            )
        if indexed_end > reader.data_len:
            warnings.append(
                f"the log ends inside a message (byte {reader.data_len}): truncated; the replay ends where the data does"
            )
    bad = sum(int(m.group(1)) for m in map(re.compile(r"Skipped (\d+) bad bytes").search, printed) if m)
    bad += sum(1 for line in printed if line.startswith("bad header"))
    if bad:
        warnings.append(f"skipped {bad} bad bytes (corrupt data)")
    return records, warnings


def _indexed_end(reader) -> int:
    """Byte offset where the last message found by the index ends."""
    ends = [
        reader.offsets[t][-1] + reader.formats[t].len for t in range(256) if reader.counts[t] and t in reader.formats
    ]
    return max(ends, default=0)


def _read_indexed(reader, records: dict[str, list]) -> None:
    while (msg := reader.recv_match(type=list(WANTED))) is not None:
        bucket = records.get(msg.get_type())
        if bucket is not None:  # recv_match adds MSG, STAT, ... of its own
            bucket.append(msg)


def _read_sequential(reader, records: dict[str, list]) -> None:
    reader.rewind()
    while (msg := reader.recv_msg()) is not None:
        bucket = records.get(msg.get_type())
        if bucket is not None:
            bucket.append(msg)


def _times(msgs) -> np.ndarray:
    return frames.us_to_s(np.array([m.TimeUS for m in msgs], dtype=float))


def flight_from_records(path: Path, records: dict[str, list], replay_config, warnings: list[str]) -> FlightLog:
    """Assemble the channels; raises :class:`LogError` naming what is missing."""
    if not any(records.values()):
        raise LogError(f"{path}: no usable messages could be read")
    params = {m.Name: float(m.Value) for m in records.get("PARM", [])}
    jump = replay_config.max_gap_s
    attitude = _attitude(path, records.get("ATT", []), jump, warnings)
    velocity = _velocity(path, records, jump, warnings)
    thrust, hover = _thrust(path, records.get("CTUN", []), params, replay_config, jump, warnings)
    armed = _armed(records)
    return FlightLog(
        path=path,
        format="dataflash",
        velocity=velocity,
        attitude=attitude,
        thrust_ratio=thrust,
        mode=_mode(records.get("MODE", [])),
        armed=armed,
        flying=_flying(records, armed, warnings),
        params=params,
        hover_throttle=hover,
        warnings=warnings,
    )


def _attitude(path, msgs, jump, warnings) -> Channel:
    if not msgs:
        raise LogError(f"{path}: no attitude: the log has no ATT messages")
    angles = [[frames.deg_to_rad(m.Roll), frames.deg_to_rad(m.Pitch), frames.deg_to_rad(m.Yaw)] for m in msgs]
    return make_channel(_times(msgs), angles, "ATT", -7.0, 7.0, jump, warnings)


def _velocity(path, records, jump, warnings) -> Channel:
    for name in ("XKF1", "NKF1"):
        msgs = records.get(name, [])
        if msgs:
            cores = {getattr(m, "C", 0) for m in msgs}
            core = min(cores)
            msgs = [m for m in msgs if getattr(m, "C", 0) == core]
            values = [[m.VN, m.VE, m.VD] for m in msgs]
            return make_channel(
                _times(msgs), values, f"{name} (core {core})", -MAX_SPEED_M_S, MAX_SPEED_M_S, jump, warnings
            )
    msgs = records.get("POS", [])
    if len(msgs) < 3:
        raise LogError(f"{path}: no velocity: the log has neither EKF velocities (XKF1/NKF1) nor POS positions")
    warnings.append("velocity from POS positions by differences (no XKF1/NKF1): expect a noisier estimate")
    lat0, lon0 = msgs[0].Lat, msgs[0].Lng
    ned = np.array([[*frames.latlon_to_ned_offset(lat0, lon0, m.Lat, m.Lng), -m.Alt] for m in msgs])
    t = _times(msgs)
    keep = np.concatenate(([True], np.diff(t) > 0.0))  # np.gradient needs distinct times
    t, ned = t[keep], ned[keep]
    velocity = np.column_stack([np.gradient(ned[:, c], t) for c in range(3)])
    return make_channel(t, velocity, "POS (differentiated)", -MAX_SPEED_M_S, MAX_SPEED_M_S, jump, warnings)


def _thrust(path, msgs, params, replay_config, jump, warnings) -> tuple[Channel, float]:
    """T / (m g) = ThO / hover (module docstring of :mod:`.motors`)."""
    if not msgs:
        raise LogError(f"{path}: no thrust: the log has no CTUN messages (throttle out, ThO)")
    if replay_config.hover_throttle == 0.0 and hasattr(msgs[0], "ThH"):
        hover, hover_source = np.array([m.ThH for m in msgs], dtype=float), "CTUN.ThH"
    else:
        value, hover_source = hover_throttle(path, params, replay_config, warnings, also=" and CTUN no ThH")
        hover = np.full(len(msgs), value)
    throttle = np.array([m.ThO for m in msgs], dtype=float)
    # ThO and ThH are 0..1 fractions; a corrupt sample lands outside (cleaned below)
    pairs = make_channel(_times(msgs), np.column_stack([throttle, hover]), "CTUN", -0.01, 1.01, jump, warnings)
    ok = pairs.values[:, 1] > 0.05
    ratio = np.clip(pairs.values[ok, 0], 0.0, 1.0) / pairs.values[ok, 1]
    hover_used = float(np.median(pairs.values[ok, 1])) if ok.any() else float("nan")
    return Channel(pairs.time_s[ok], ratio[:, None], f"CTUN.ThO / {hover_source}"), hover_used


def _mode(msgs) -> StepSignal:
    names = [
        mavutil.mode_mapping_acm.get(int(getattr(m, "ModeNum", m.Mode)), f"MODE{int(getattr(m, 'ModeNum', m.Mode))}")
        for m in msgs
    ]
    return StepSignal(list(_times(msgs)), names, "UNKNOWN")


def _armed(records) -> StepSignal:
    events = [(float(t), bool(m.ArmState)) for m, t in zip(records.get("ARM", []), _times(records.get("ARM", [])))]
    ev = records.get("EV", [])
    events += [(float(t), m.Id == EV_ARMED) for m, t in zip(ev, _times(ev)) if m.Id in (EV_ARMED, EV_DISARMED)]
    events.sort(key=lambda e: e[0])
    # by default ArduPilot logs only while armed (LOG_DISARMED = 0): a log whose first
    # arming record is a disarm was armed from its start
    initial = (not events[0][1]) if events else True
    return StepSignal([e[0] for e in events], [e[1] for e in events], initial)


def _flying(records, armed: StepSignal, warnings: list[str]) -> StepSignal:
    ev = records.get("EV", [])
    events = [
        (float(t), m.Id == EV_NOT_LANDED) for m, t in zip(ev, _times(ev)) if m.Id in (EV_NOT_LANDED, EV_LAND_COMPLETE)
    ]
    if not events:
        warnings.append("no land-detector events (EV 18/28) in the log: every armed moment counts as flying")
        return armed
    events += [(t, False) for t, a in zip(armed.times_s, armed.values) if not a]
    events.sort(key=lambda e: e[0])
    return StepSignal([e[0] for e in events], [e[1] for e in events], False)
