"""What a flight log gives the replay, whatever its format, and how it is resampled.

A reader (``dataflash`` for .BIN, ``tlog`` for MAVLink telemetry logs) turns a log into
a :class:`FlightLog`: three sampled channels (NED velocity, ZYX attitude, thrust as a
fraction of the weight) on their own irregular time stamps, plus the step signals
(mode, armed, flying) and the parameters the log carries. The replay then resamples
every channel onto one fixed step (the observer runs at its live rate), by
linear interpolation between neighbouring samples; a grid point whose neighbours are
further apart than ``max_gap_s`` is invalid (the observer restarts after it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

MAX_SPEED_M_S = 150.0
"""Velocities beyond this are corrupt samples, not flight."""


class LogError(ValueError):
    """The log cannot be replayed: it lacks a message or parameter, or is unreadable."""


@dataclass
class Channel:
    """Samples of one signal group: ``values[i]`` (k columns) taken at ``time_s[i]``."""

    time_s: np.ndarray
    values: np.ndarray
    source: str

    def __len__(self) -> int:
        return int(self.time_s.size)


@dataclass
class StepSignal:
    """A piecewise-constant signal: ``values[i]`` holds from ``times_s[i]`` on."""

    times_s: list[float]
    values: list
    initial: object

    def at(self, t: np.ndarray) -> list:
        idx = np.searchsorted(np.asarray(self.times_s, dtype=float), t, side="right") - 1
        return [self.values[i] if i >= 0 else self.initial for i in idx]

    def changes(self) -> list[tuple[float, object]]:
        """(time, value) at each real change, repeated values dropped."""
        out: list[tuple[float, object]] = []
        last = self.initial
        for t, v in zip(self.times_s, self.values):
            if v != last:
                out.append((t, v))
                last = v
        return out


@dataclass
class FlightLog:
    """Everything the replay needs from one log (SI, NED, rad)."""

    path: Path
    format: str  # "dataflash" | "tlog"
    velocity: Channel  # (vn, ve, vd) m/s
    attitude: Channel  # (roll, pitch, yaw) rad
    thrust_ratio: Channel  # (T / (m g),) with the log's own hover throttle
    mode: StepSignal  # flight mode name
    armed: StepSignal  # bool
    flying: StepSignal  # bool, the autopilot's own land detector
    params: dict[str, float]
    hover_throttle: float  # the hover throttle thrust_ratio is scaled with
    warnings: list[str] = field(default_factory=list)
    true_force: Channel | None = None  # (fx, fy) N NED, where a simulator logged its truth

    @property
    def sources(self) -> dict[str, str]:
        return {"velocity": self.velocity.source, "attitude": self.attitude.source, "thrust": self.thrust_ratio.source}


def clean_samples(time_s, values, lower: float, upper: float, max_jump_s: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Drop samples a corrupt log can produce: non-finite or out-of-range values, time
    stamps that go backwards, and isolated time stamps far ahead of both neighbours.

    ``values`` is (N, k); returns the kept time stamps, values and the count dropped.
    """
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(values, dtype=float).reshape(t.size, -1)
    ok = np.isfinite(t) & np.all(np.isfinite(v), axis=1) & np.all((v >= lower) & (v <= upper), axis=1)
    keep = np.zeros(t.size, dtype=bool)
    last = -math.inf
    idx = np.nonzero(ok)[0]
    for j, i in enumerate(idx):
        ti = t[i]
        if ti < last:
            continue
        nxt = t[idx[j + 1]] if j + 1 < idx.size else math.inf
        if ti - last > max_jump_s and nxt < ti and last > -math.inf:
            continue  # a lone stamp far in the future, the next one comes back: corrupt
        keep[i] = True
        last = ti
    return t[keep], v[keep], int(t.size - keep.sum())


def make_channel(
    time_s, values, source: str, lower: float, upper: float, max_jump_s: float, warnings: list[str]
) -> Channel:
    t, v, dropped = clean_samples(time_s, values, lower, upper, max_jump_s)
    if dropped:
        warnings.append(
            f"{source}: dropped {dropped} of {dropped + t.size} samples (non-finite, out of range or out of time order)"
        )
    return Channel(t, v, source)


def resample(
    channel: Channel, grid_s: np.ndarray, max_gap_s: float, unwrap_columns: tuple[int, ...] = ()
) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation onto ``grid_s``; returns (values (N, k), valid (N,)).

    Columns listed in ``unwrap_columns`` are angles, unwrapped before interpolating.
    """
    t, v = channel.time_s, channel.values.copy()
    for c in unwrap_columns:
        v[:, c] = np.unwrap(v[:, c])
    out = np.column_stack([np.interp(grid_s, t, v[:, c]) for c in range(v.shape[1])])
    right = np.searchsorted(t, grid_s, side="left")
    exact = (right < t.size) & (t[np.minimum(right, t.size - 1)] == grid_s)
    inside = (right > 0) & (right < t.size)
    gap = np.full(grid_s.size, np.inf)
    gap[inside] = t[right[inside]] - t[right[inside] - 1]
    return out, exact | (inside & (gap <= max_gap_s))


def hover_throttle(
    path: Path, params: dict[str, float], replay_config, warnings: list[str], also: str = ""
) -> tuple[float, str]:
    """(hover throttle, where it came from): ``replay.hover_throttle`` when set, else
    the log's MOT_THST_HOVER, else, when the thrust scale is learned in flight (which
    corrects the starting value), ArduCopter's default; else :class:`LogError`.
    ``also`` names another place the log lacks it (CTUN.ThH)."""
    if replay_config.hover_throttle > 0.0:
        return replay_config.hover_throttle, "replay.hover_throttle"
    if "MOT_THST_HOVER" in params:
        return params["MOT_THST_HOVER"], "MOT_THST_HOVER"
    missing = f"the log has no MOT_THST_HOVER parameter{also}"
    if replay_config.learn_thrust_scale:
        default = replay_config.param_defaults.mot_thst_hover
        warnings.append(
            f"{missing}: starting from {default:g} (config replay.param_defaults.mot_thst_hover);"
            " the thrust scale learned in flight corrects it"
        )
        return default, "MOT_THST_HOVER default"
    raise LogError(
        f"{path}: no hover throttle: {missing} (set replay.hover_throttle, or replay.learn_thrust_scale: true)"
    )
