"""``stwind-companion campaign`` and ``stwind-companion tune`` (docs/architecture.md#campaigns).

campaign CAMPAIGN.yaml [--out DIR] [--scheduler ADDR] [--workers N] [--resume] [--serial]
campaign report DIR [--worst N]
campaign replay DIR KEY [--plot FILE.png]
tune --vehicle PRESET|FILE [--config FILE] [--campaign FILE] [--trials N] [--start FILE] [--out DIR] ...
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

log = logging.getLogger(__name__)

DEFAULT_TUNE_CAMPAIGN = "tune-small.yaml"


def _command_error(msg: str):
    from stwind_companion.cli import CommandError

    return CommandError(msg)


def _cluster_args(p) -> None:
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:8786",
        help="a running Dask scheduler (default: a LocalCluster)",
    )
    p.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: one per core)")
    p.add_argument("--serial", action="store_true", help="run in this process, no Dask")


def register(sub) -> None:
    p = sub.add_parser(
        "campaign",
        help="Monte-Carlo runs of the simulator on Dask; 'campaign report DIR' draws them",
        description="campaign CAMPAIGN.yaml [options] | campaign report DIR | campaign replay DIR KEY",
    )
    p.add_argument("target", nargs="+", metavar="CAMPAIGN.yaml | report DIR | replay DIR KEY")
    p.add_argument("--out", default=None, metavar="DIR", help="results folder (default: campaign-NAME)")
    p.add_argument("--resume", action="store_true", help="skip the runs already in --out")
    p.add_argument("--worst", type=int, default=10, help="report: worst runs listed")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="replay: draw the run")
    _cluster_args(p)
    p.set_defaults(func=campaign_main)

    t = sub.add_parser("tune", help="Optuna search of the sta-observer gains on a small campaign, on Dask")
    t.add_argument(
        "--vehicle",
        required=True,
        metavar="PRESET|FILE",
        help="the simulated vehicle: a preset of config/vehicles/ or a file (as sim --vehicle)",
    )
    t.add_argument("--config", default=None, metavar="FILE", help="the companion's config for it (its vehicle profile)")
    t.add_argument(
        "--campaign",
        default=None,
        metavar="FILE",
        help=f"the scoring campaign (default config/campaigns/{DEFAULT_TUNE_CAMPAIGN})",
    )
    t.add_argument("--trials", type=int, default=40)
    t.add_argument(
        "--start",
        default=None,
        metavar="GAINS.yaml",
        help="gains the study starts from and is scored against (default: the vehicle's)",
    )
    t.add_argument(
        "--metric",
        default="rmse_steady",
        choices=("rmse_steady", "rmse_xy", "max_err"),
        help="the tracking figure whose 95th percentile is the objective",
    )
    t.add_argument("--seed", type=int, default=1, help="sampler seed")
    t.add_argument("--out", default="tune-out", metavar="DIR")
    _cluster_args(t)
    t.set_defaults(func=tune_main)


def campaign_main(args) -> int:
    target = args.target
    if target[0] == "report":
        if len(target) != 2:
            raise _command_error("usage: campaign report DIR")
        from stwind_companion.campaign.report import write_report

        report = write_report(Path(target[1]), worst=args.worst)
        print(report["text"])
        return 0
    if target[0] == "replay":
        if len(target) != 3:
            raise _command_error("usage: campaign replay DIR KEY")
        from stwind_companion.campaign.report import replay

        print(json.dumps(replay(Path(target[1]), target[2], args.plot), indent=2))
        return 0
    if len(target) != 1:
        raise _command_error(f"one campaign file expected, got {' '.join(target)}")
    from stwind_companion.campaign.engine import run_campaign
    from stwind_companion.campaign.spec import load_campaign

    campaign = load_campaign(target[0])
    out = Path(args.out or f"campaign-{campaign.name}")
    summary = run_campaign(
        campaign, out, scheduler=args.scheduler, workers=args.workers, resume=args.resume, serial=args.serial
    )
    s = summary["this_session"]
    print(
        f"campaign {campaign.name}: {summary['runs']} runs in {out} ({summary['failed']} failed), "
        f"{s['runs']} this time in {summary['wall_s']:.1f} s on {summary['workers']} worker(s): "
        f"{(s['sim_s_per_wall_s_per_core'] or 0):.1f} simulated s per wall s per core"
    )
    print("outcomes: " + ", ".join(f"{k} {v}" for k, v in summary["outcomes"].items()))
    print(f"report: stwind-companion campaign report {out}")
    return 0


def tune_main(args) -> int:
    from stwind_companion.campaign.tune import tune
    from stwind_companion.config import config_dir

    campaign = args.campaign or str(config_dir() / "campaigns" / DEFAULT_TUNE_CAMPAIGN)
    result = tune(
        args.vehicle,
        campaign,
        Path(args.out),
        config=args.config,
        trials=args.trials,
        start=args.start,
        metric=args.metric,
        seed=args.seed,
        scheduler=args.scheduler,
        workers=args.workers,
        serial=args.serial,
    )
    json.dump(
        {k: result[k] for k in ("best_score", "start_score", "defaults_score", "gains_file", "plot")},
        sys.stdout,
        indent=2,
    )
    print()
    return 0
