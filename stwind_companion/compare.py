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

The figures are computed in :mod:`.compare_figures`, the flights flown by
:mod:`.compare_flights`; this module runs them and reports the table.
"""

from __future__ import annotations

import json
import logging
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path

from stwind_companion.compare_figures import (
    TrackingFigures,
    flight_figures,
    ramp_figures,
    tracking_figures,
)
from stwind_companion.compare_flights import (
    AUTOPILOTS,
    PRESET,
    RAMP_FROM_M_S,
    RAMP_LAYERS,
    RAMP_RATE_M_S2,
    RAMP_TO_M_S,
    WIND_FROM_DEG,
    WindRamp,
    autopilot,
    fake_autopilot,
    fly_companion,
    write_companion_config,
)

log = logging.getLogger(__name__)

BAND = 0.30
"""The fake must land within this fraction of the real firmware on every figure."""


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
            with autopilot(ap, folder, wind, binary, preset, speedup, seed) as urls:
                flight = fly_companion(folder, urls, mass, speedup, timeout_s)
            row[ap] = asdict(flight_figures(flight, mass))
            log.info("%s, %g m/s: %s", ap, wind, row[ap])
        add_ratios(row)
        results["winds"][f"{wind:g}"] = row
    if ramp:
        row = {}
        for ap in autopilots:
            folder = root / f"{ap}-ramp"
            folder.mkdir(parents=True, exist_ok=True)
            log.info("%s autopilot, wind ramp %g -> %g m/s: flying (%s)", ap, RAMP_FROM_M_S, RAMP_TO_M_S, folder)
            pilot = WindRamp()
            with autopilot(ap, folder, RAMP_FROM_M_S, binary, preset, speedup, seed) as urls:
                flight = fly_companion(folder, urls, mass, speedup, timeout_s, "hover", RAMP_LAYERS, pilot)
            row[ap] = asdict(ramp_figures(flight, pilot))
            log.info("%s, ramp: %s", ap, row[ap])
        add_ratios(row)
        results["ramp"] = row
    return results


def add_ratios(row: dict) -> None:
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


__all__ = [
    "AUTOPILOTS",
    "BAND",
    "FIGURES",
    "PRESET",
    "RAMP_FIGURES",
    "TrackingFigures",
    "WindRamp",
    "add_ratios",
    "compare",
    "fake_autopilot",
    "flight_figures",
    "fly_companion",
    "format_table",
    "main",
    "ramp_figures",
    "tracking_figures",
    "within_band",
    "write_companion_config",
]
