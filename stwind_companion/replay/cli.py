"""``stwind-companion replay LOG``: wind forces and would-be alarms from a flight log.

Writes ``<out>/<log>_<ext>-wind.csv`` (per sample) and ``<out>/<log>_<ext>-summary.json``,
prints the summary (as JSON with ``--json``) and draws ``--plot FILE.png``. A log that
lacks what the replay needs, or a bad ``--mass-kg``, ends with a one-line error.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

from stwind_companion.cli import CommandError
from stwind_companion.config import load_config
from stwind_companion.replay import LogError, replay_log
from stwind_companion.replay.output import format_text, output_stem, plot, write_csv, write_json
from stwind_companion.replay.summary import summarize

log = logging.getLogger(__name__)


def register(sub) -> None:
    p = sub.add_parser("replay", help="wind-force estimates and would-be wind alarms from a .BIN or .tlog flight log")
    p.add_argument("log", metavar="LOG", help="ArduPilot DataFlash log (.BIN) or MAVLink telemetry log (.tlog)")
    p.add_argument("--config", default=None, help="YAML file overriding config/default.yaml")
    p.add_argument("--mass-kg", type=float, default=None, help="vehicle mass (default: the config's vehicle.mass_kg)")
    p.add_argument("--out", default=".", metavar="DIR", help="folder for the CSV and summary JSON (default: .)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="draw the estimated forces (the paper's Fig. 6)")
    p.set_defaults(func=main)


def main(args) -> int:
    config = load_config(args.config)
    if args.mass_kg is None:
        log.warning(
            "no --mass-kg: forces in N assume the config's vehicle.mass_kg = %g kg (m/s^2 figures do not depend on it)",
            config.vehicle.mass_kg,
        )
    try:
        result = replay_log(args.log, config, args.mass_kg)
    except LogError as exc:
        raise CommandError(str(exc)) from exc
    for warning in result.warnings:
        log.warning("%s: %s", Path(args.log).name, warning)
    summary = summarize(result)
    out = Path(args.out)
    stem = output_stem(Path(args.log))
    try:
        summary["csv"] = str(write_csv(result, out / f"{stem}-wind.csv"))
        summary["summary_json"] = str(out / f"{stem}-summary.json")
        if args.plot:
            summary["plot"] = str(plot(result, Path(args.plot)))
        write_json(summary, Path(summary["summary_json"]))
    except OSError as exc:
        raise CommandError(f"cannot write the outputs: {exc}") from exc
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
    else:
        print(format_text(summary))
        print(f"  wrote {summary['csv']}, {summary['summary_json']}" + (f", {summary['plot']}" if args.plot else ""))
    return 0
