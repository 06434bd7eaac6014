"""Replay speed, for ``stwind-companion bench`` (the target: well under a second per minute
of flight). Measured, never asserted in the unit tests: wall time depends on the machine.

    from stwind_companion.replay.bench import bench_replay
    bench_replay(["calm/00000001.BIN", "calm/flight.tlog"], config, mass_kg=3.0)
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from stwind_companion.replay import read_log, replay_flight

REPOSITORY_LOGS = Path(__file__).resolve().parents[2] / "tests" / "data" / "arducopter-sitl"
"""The real ArduCopter SITL logs of the replay tests, in a checkout of the repository."""


def bench_replay(paths, config, mass_kg: float | None = None, repeats: int = 3) -> list[dict]:
    """Best-of-``repeats`` wall time to read and to replay each log, per minute of flight."""
    mass = config.vehicle.mass_kg if mass_kg is None else mass_kg
    clock = time.perf_counter
    out = []
    for path in map(Path, paths):
        read_s, replay_s = [], []
        for _ in range(repeats):
            t0 = clock()
            flight = read_log(path, config)
            t1 = clock()
            result = replay_flight(flight, config, mass, "bench")
            read_s.append(t1 - t0)
            replay_s.append(clock() - t1)
        flying_min = np.count_nonzero(result.flying & result.valid) / result.rate_hz / 60.0
        span_min = (result.time_s[-1] - result.time_s[0]) / 60.0
        total = min(read_s) + min(replay_s)
        out.append(
            {
                "log": str(path),
                "log_minutes": round(span_min, 3),
                "flight_minutes": round(flying_min, 3),
                "read_s": round(min(read_s), 4),
                "replay_s": round(min(replay_s), 4),
                "seconds_per_flight_minute": round(total / flying_min, 4) if flying_min > 0 else None,
                "seconds_per_log_minute": round(total / span_min, 4),
            }
        )
    return out
