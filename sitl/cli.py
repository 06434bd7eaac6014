"""``stwind-sitl``: the fake ArduCopter as a process.

    stwind-sitl --connect udpout:127.0.0.1:14550 --connect tcpin:127.0.0.1:5760 \\
        [--config FILE] [--speedup N] [--lockstep] [--wind-force N --wind-dir-deg D] \\
        [--wind-speed M_S --turbulence M_S] [--noise/--no-noise] [--seed S] \\
        [--home LAT,LON,ALT] [--airborne] [--signing-key HEX]

Once every link is open it prints one line per link on stdout,
``stwind-sitl: ready <url> port <n>`` (a parent process started with port 0 reads the
port from it), logs one line per mode change / arming / failsafe / STATUSTEXT, and exits
cleanly (status 0) on SIGINT or SIGTERM. ``--wind-dir-deg`` is the direction the force
pushes toward; ``--wind-from-deg`` is where an air-velocity wind comes from
(SIM_WIND_DIR). ``--turbulence`` is the Dryden W20 intensity (m/s).
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
import time

from sitl.config import load_sitl_config
from stwind_companion.typedconfig import ConfigError

logger = logging.getLogger(__name__)


def _home(text: str) -> tuple[float, float, float]:
    try:
        lat, lon, alt = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LON,ALT, got {text!r}") from None
    return lat, lon, alt


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value >= 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


def _positive(text: str) -> float:
    value = _non_negative(text)
    if value == 0.0:
        raise argparse.ArgumentTypeError("expected a number > 0")
    return value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="stwind-sitl", description="Fake ArduCopter autopilot over MAVLink 2 with quadrotor physics."
    )
    p.add_argument(
        "--connect",
        action="append",
        required=True,
        metavar="URL",
        help="pymavlink link: udpout:HOST:PORT, udpin:HOST:PORT, tcpin:HOST:PORT (repeatable)",
    )
    p.add_argument(
        "--config", metavar="FILE", help="simulator config over sitl/defaults.yaml (e.g. a preset of config/vehicles/)"
    )
    p.add_argument(
        "--speedup", type=_positive, default=None, help="sim time per wall time (default 1; with --lockstep: unlimited)"
    )
    p.add_argument(
        "--lockstep", action="store_true", help="advance one control period per companion setpoint (or timeout)"
    )
    p.add_argument(
        "--wind-force", type=_non_negative, default=0.0, metavar="N", help="wind as a force, N (SIM_WIND_FORCE)"
    )
    p.add_argument(
        "--wind-dir-deg",
        type=float,
        default=90.0,
        metavar="D",
        help="direction the force pushes toward, deg true (default 90: east)",
    )
    p.add_argument(
        "--wind-speed", type=_non_negative, default=0.0, metavar="M_S", help="air-velocity wind, m/s (SIM_WIND_SPD)"
    )
    p.add_argument(
        "--wind-from-deg",
        type=float,
        default=270.0,
        metavar="D",
        help="where the air wind comes FROM, deg (SIM_WIND_DIR)",
    )
    p.add_argument(
        "--turbulence",
        type=_non_negative,
        default=0.0,
        metavar="M_S",
        help="Dryden turbulence W20, m/s (SIM_WIND_TURB)",
    )
    p.add_argument(
        "--noise", action=argparse.BooleanOptionalAction, default=False, help="state-estimate noise (default off)"
    )
    p.add_argument("--seed", type=int, default=None, help="seed for noise and turbulence (default sim.seed)")
    p.add_argument("--home", type=_home, default=None, metavar="LAT,LON,ALT", help="EKF origin / home (alt m AMSL)")
    p.add_argument("--airborne", action="store_true", help="start hovering at 2 m in GUIDED, armed, EKF healthy")
    p.add_argument("--signing-key", default=None, metavar="HEX", help="MAVLink 2 signing key, 64 hex digits")
    p.add_argument("-v", "--verbose", action="count", default=0, help="debug logging")
    return p


def run(args: argparse.Namespace, stop: threading.Event) -> int:
    """Start the server from parsed ``args`` and serve until ``stop`` is set."""
    from sitl.autopilot.sim_wind import ParameterWind
    from sitl.server import FakeAutopilot, parse_signing_key

    config = load_sitl_config(args.config)
    seed = config.sim.seed if args.seed is None else args.seed
    wind = ParameterWind(
        config,
        args.wind_speed,
        args.wind_from_deg % 360.0,
        args.turbulence,
        args.wind_force,
        args.wind_dir_deg % 360.0,
        seed,
    )
    key = parse_signing_key(args.signing_key) if args.signing_key is not None else None
    fa = FakeAutopilot(
        config,
        args.connect,
        speedup=args.speedup,
        lockstep=args.lockstep,
        wind=wind,
        noise=args.noise,
        seed=seed,
        home=args.home,
        airborne=args.airborne,
        signing_key=key,
    )
    fa.start()
    for link in fa.links:
        print(f"stwind-sitl: ready {link.url} port {link.port}", flush=True)
    try:
        # sleep and look, never stop.wait(): SIGINT's handler sets ``stop``, and an
        # Event.set() in a handler that interrupts this thread's own wait() on the same
        # Event deadlocks on its lock (the process then ignored SIGINT, seen once in a test)
        while not stop.is_set() and fa.running:
            time.sleep(0.2)
    finally:
        fa.stop()
    if fa.error is not None:
        print(f"stwind-sitl: error: {fa.error}", file=sys.stderr)
        return 1
    s = fa.stats()
    logger.info(
        "stopped at sim %.1f s after %.1f s wall (%d sent, %d received, %d bad)",
        s["sim_time_s"],
        s["wall_time_s"],
        s["sent"],
        s["received"],
        s["bad_data"],
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(asctime)s %(levelname)-7s %(name)s: %(message)s",
        datefmt="%H:%M:%S",
    )
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        return run(args, stop)
    except ConfigError as exc:
        print(f"stwind-sitl: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
