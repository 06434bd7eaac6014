"""``stwind-companion sim``: the scenarios of docs/method.md#scenarios-and-metrics for several controllers on the same plant."""

from __future__ import annotations

import argparse
import json
import logging
import sys

from stwind_companion.config import CONTROLLER_NAMES, load_config
from stwind_companion.simulation.configs import DEFAULT_VEHICLE, load_plant
from stwind_companion.simulation.metrics import compute_metrics
from stwind_companion.simulation.runner import run_scenario
from stwind_companion.simulation.scenarios import SCENARIOS, get_scenario

log = logging.getLogger(__name__)

COLUMNS = (
    ("mse_x", "MSE x m2", "{:.5f}"),
    ("mse_y", "MSE y m2", "{:.5f}"),
    ("rmse_xy", "RMSE m", "{:.4f}"),
    ("max_err", "max m", "{:.3f}"),
    ("rmse_steady", "RMSE>15s m", "{:.4f}"),
    ("force_rms_err", "F err N", "{:.3f}"),
    ("peak_force_estimate_n", "F peak N", "{:.2f}"),
    ("max_tilt_deg", "tilt deg", "{:.1f}"),
    ("alarm_time_s", "alarm s", "{:.2f}"),
    ("detection_delay_s", "delay s", "{:.2f}"),
    ("warnings", "warn", "{}"),
)


def register(sub) -> None:
    p = sub.add_parser("sim", help="run a named scenario in-process for several controllers")
    p.add_argument("--scenario", required=True, choices=sorted(SCENARIOS))
    p.add_argument("--wind", type=float, default=None, help="wind force in N (scenario default if omitted)")
    p.add_argument("--controllers", default=",".join(CONTROLLER_NAMES), help="comma-separated controller names")
    p.add_argument(
        "--noise", action=argparse.BooleanOptionalAction, default=None, help="sensor noise (scenario default)"
    )
    p.add_argument("--seed", type=int, default=None, help="noise/turbulence seed (the simulator config's sim.seed)")
    p.add_argument("--duration", type=float, default=None, help="override the scenario duration (s)")
    p.add_argument("--config", default=None, help="the companion's config over config/default.yaml")
    add_plant_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="draw track and wind-force figures")
    p.set_defaults(func=main)


def add_plant_arguments(p) -> None:
    """``--vehicle`` and ``--sitl-config``: the simulated vehicle (shared by ``sim`` and ``demo``)."""
    p.add_argument(
        "--vehicle",
        default=DEFAULT_VEHICLE,
        metavar="PRESET|FILE",
        help=f"simulated vehicle: a preset of config/vehicles/ or a file (default {DEFAULT_VEHICLE})",
    )
    p.add_argument("--sitl-config", default=None, metavar="FILE", help="the simulator's config over the vehicle preset")


def parse_controllers(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in CONTROLLER_NAMES]
    if unknown or not names:
        from stwind_companion.cli import CommandError

        raise CommandError(
            f"unknown controller(s) {', '.join(unknown) or '(none)'}; known: {', '.join(CONTROLLER_NAMES)}"
        )
    return names


def main(args) -> int:
    config = load_config(args.config)
    plant = load_plant(args.vehicle, args.sitl_config)
    scenario = get_scenario(args.scenario)
    names = parse_controllers(args.controllers)
    wind = scenario.default_wind_n if args.wind is None else args.wind
    noise = scenario.noise_default if args.noise is None else args.noise
    runs, results = [], {}
    for i, name in enumerate(names, 1):
        log.info(
            "[%d/%d] %s: %s, wind %.2f N, noise %s", i, len(names), scenario.name, name, wind, "on" if noise else "off"
        )
        run = run_scenario(
            config,
            scenario,
            name,
            wind_n=wind,
            noise=noise,
            seed=args.seed,
            duration_s=args.duration,
            plant_config=plant,
        )
        runs.append(run)
        results[name] = compute_metrics(run, run.alarm_levels_n[1], has_observer=name.endswith("observer")).to_dict()
    seed = args.seed if args.seed is not None else plant.sim.seed
    out = {
        "scenario": scenario.name,
        "wind_n": wind,
        "noise": noise,
        "seed": seed,
        "alarm_levels_n": runs[0].alarm_levels_n,
        "results": results,
    }
    if args.plot:
        from stwind_companion.simulation.plotting import plot_runs

        path = plot_runs(
            runs,
            args.plot,
            f"{scenario.name}, wind {wind:g} N, noise {'on' if noise else 'off'}",
            runs[0].alarm_levels_n,
        )
        out["plot"] = str(path)
    if args.json:
        json.dump(out, sys.stdout, indent=2)
        print()
    else:
        print(format_table(out))
    return 0


def format_table(out: dict) -> str:
    head = f"{'controller':<14}" + "".join(f"{label:>12}" for _, label, _ in COLUMNS)
    lines = [f"scenario {out['scenario']}, wind {out['wind_n']:g} N, noise {'on' if out['noise'] else 'off'}", head]
    for name, r in out["results"].items():
        cells = "".join(f"{(fmt.format(r[key]) if r[key] is not None else '-'):>12}" for key, _, fmt in COLUMNS)
        lines.append(f"{name:<14}{cells}")
    if "plot" in out:
        lines.append(f"plot: {out['plot']}")
    return "\n".join(lines)
