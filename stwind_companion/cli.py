"""``stwind-companion`` command line: one subcommand per module.

Each module listed in :data:`COMMANDS` provides ``register(subparsers)``, which adds its
sub-parser and sets ``func`` (called with the parsed args, returns the exit status).
The CLI owns logging set-up and turns expected errors (bad config, failed flight
preconditions) into a one-line message and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from stwind_companion import __version__
from stwind_companion.config import ConfigError

COMMANDS = (
    "stwind_companion.simulation.cli",
    "stwind_companion.bench",
    "stwind_companion.replay.cli",
    "stwind_companion.app.cli",
    "stwind_companion.service.cli",
    "stwind_companion.campaign.cli",
)


class CommandError(RuntimeError):
    """An expected failure of a command, reported as one line (exit status 2)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="stwind-companion", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)")
    parser.add_argument("-q", "--quiet", action="store_true", help="warnings and errors only")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def setup_logging(verbose: int, quiet: bool) -> None:
    level = logging.WARNING if quiet else (logging.INFO if verbose <= 1 else logging.DEBUG)
    if verbose == 0 and not quiet:
        level = logging.INFO
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)-7s %(name)s: %(message)s", datefmt="%H:%M:%S")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    setup_logging(args.verbose, args.quiet)
    try:
        return int(args.func(args) or 0)
    except (ConfigError, CommandError) as exc:
        print(f"stwind-companion {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
