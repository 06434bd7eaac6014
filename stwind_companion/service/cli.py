"""``stwind-companion check``: the preflight report (see :mod:`.check`)."""

from __future__ import annotations

import logging

from stwind_companion.cli import CommandError

log = logging.getLogger(__name__)


def register(sub) -> None:
    p = sub.add_parser("check", help="preflight report without arming: link, parameters, rates, EKF, config, logs")
    p.add_argument(
        "--connect",
        metavar="URL",
        default=None,
        help="pymavlink URL as for run, e.g. udpin:127.0.0.1:14550 (default: mavlink.connect)",
    )
    p.add_argument("--config", metavar="FILE", default=None, help="YAML overriding config/default.yaml")
    p.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="S",
        help="vehicle seconds to wait for the first HEARTBEAT (default: service.check_heartbeat_timeout_s)",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="vehicle seconds the message rates are measured over (default: service.check_rate_window_s)",
    )
    p.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        metavar="N",
        help="vehicle seconds per wall second (a simulator at --speedup N); 1 on a real vehicle",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=check_main)


def check_main(args) -> int:
    from stwind_companion.service.check import report_json, run_check

    for name in ("timeout", "duration", "time_scale"):
        value = getattr(args, name)
        if value is not None and not 0.0 < value < 1e6:
            raise CommandError(f"--{name.replace('_', '-')} must be > 0, got {value}")
    report = run_check(
        args.config,
        args.connect,
        time_scale=args.time_scale,
        heartbeat_timeout_s=args.timeout,
        rate_window_s=args.duration,
    )
    print(report_json(report) if args.json else report.text())
    return 0 if report.ok else 1
