"""Subcommands of the companion app: ``run``, ``demo``, ``plot``."""

from __future__ import annotations

import json
import logging

from stwind_companion.cli import CommandError
from stwind_companion.config import CONTROLLER_NAMES, load_config, replace_in

log = logging.getLogger(__name__)


def register(sub) -> None:
    p = sub.add_parser("run", help="fly the mission on a vehicle (or stwind-sitl) over MAVLink")
    p.add_argument(
        "--connect",
        metavar="URL",
        default=None,
        help="pymavlink URL, e.g. udpin:0.0.0.0:14550, tcp:127.0.0.1:5760, /dev/serial0,921600 "
        "(default: mavlink.connect)",
    )
    p.add_argument("--config", metavar="FILE", default=None, help="YAML overriding config/default.yaml")
    p.add_argument(
        "--mission", metavar="NAME|FILE", default=None, help="hover, line, circle, figure8 or a mission YAML"
    )
    p.add_argument("--controller", choices=CONTROLLER_NAMES, default=None)
    p.add_argument("--log-dir", metavar="DIR", default=None, help="flight logs go to a new folder in DIR")
    p.add_argument("--engage", choices=("auto", "on_guided"), default=None, help="override supervisor.engage")
    p.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        metavar="N",
        help="vehicle seconds per wall second (a simulator at --speedup N); 1 on a real vehicle",
    )
    p.set_defaults(func=run_main)

    p = sub.add_parser("demo", help="auto take-off, paper-circle in 5 N, wind alarm, LAND, against the fake autopilot")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--speedup", type=float, default=None, metavar="N", help="simulator at N x real time")
    mode.add_argument("--lockstep", action="store_true", help="simulator in lock-step with the companion (default)")
    p.add_argument("--out", metavar="DIR", default="stwind-demo", help="log folder parent (default: ./stwind-demo)")
    p.add_argument("--config", metavar="FILE", default=None, help="the companion's config over config/default.yaml")
    add_plant_arguments(p)
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=demo_main)

    p = sub.add_parser("plot", help="figures of a flight from its log folder")
    p.add_argument("log_dir", metavar="LOG_DIR")
    p.add_argument("--out", metavar="FILE.png", default=None, help="default: LOG_DIR/flight.png")
    p.set_defaults(func=plot_main)


def add_plant_arguments(p) -> None:
    from stwind_companion.simulation.cli import add_plant_arguments as add

    add(p)


def run_main(args) -> int:
    from stwind_companion.app.runner import Flight
    from stwind_companion.mavlink import CommandFailed, EngageRefused, LinkError
    from stwind_companion.service import ServiceRun

    config = load_config(args.config)
    if args.engage:
        config = replace_in(config, "supervisor.engage", args.engage)
    if not args.time_scale > 0:
        raise CommandError(f"--time-scale must be > 0, got {args.time_scale}")
    flight = Flight(
        config,
        url=args.connect,
        mission=args.mission,
        controller=args.controller,
        log_dir=args.log_dir,
        time_scale=args.time_scale,
    )
    # the service: sd_notify, SIGTERM -> exit mode, restart-in-flight policy around connect + run
    service = ServiceRun(config, flight)
    try:
        code = service.fly(on_status=lambda line: log.info("%s", line))
    except (LinkError, EngageRefused, CommandFailed) as exc:
        raise CommandError(str(exc)) from None
    finally:
        summary = flight.close()
    print(
        json.dumps(
            {
                "outcome": summary.get("outcome", {}).get("reason"),
                "metrics": summary.get("metrics"),
                "log_folder": summary.get("log_folder"),
            },
            default=str,
        )
    )
    return code


def demo_main(args) -> int:
    from stwind_companion.app import demo
    from stwind_companion.mavlink import CommandFailed, EngageRefused, LinkError

    if args.speedup is not None and not args.speedup > 0:
        raise CommandError(f"--speedup must be > 0, got {args.speedup}")
    try:
        return demo.main(args)
    except (LinkError, EngageRefused, CommandFailed) as exc:
        raise CommandError(str(exc)) from None


def plot_main(args) -> int:
    from stwind_companion.app.plot import plot_flight

    try:
        path = plot_flight(args.log_dir, args.out)
    except (FileNotFoundError, ValueError) as exc:
        raise CommandError(str(exc)) from None
    print(path)
    return 0
