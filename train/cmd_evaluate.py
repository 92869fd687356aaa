"""``washout-gym evaluate``: every agent on the same scenarios and seeds -> results folder
(``results.csv``, ``report.md``, plots)."""

from __future__ import annotations

import argparse
import shlex
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--agents", nargs="+", required=True, metavar="SPEC",
                        help="agents as [NAME=]KIND[:PATH], KIND in reference, tuned (static), "
                             "ppo, sac, td3; PATH a tuner best.json, an SB3 .zip or a run "
                             "folder (its best.zip). E.g. reference tuned:runs/tune/spms/best.json "
                             "ppo:runs/train/ppo")
    parser.add_argument("--split", default="heldout",
                        choices=["heldout", "validation", "train", "all"],
                        help="scenario split to evaluate on (default %(default)s)")
    parser.add_argument("--scenarios", nargs="+", default=None, metavar="NAME",
                        help="explicit scenario names (instead of a split)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0],
                        help="reset seeds; every agent runs every scenario with each")
    parser.add_argument("--config", default="env/spms.yaml",
                        help="env config every agent is evaluated in (default %(default)s)")
    parser.add_argument("--output", default="results/eval", help="results folder")
    parser.add_argument("--plot-scenario", default=None,
                        help="scenario of the time-history plots (default: the first "
                             "non-OMCT one evaluated)")
    parser.add_argument("--no-plots", action="store_true", help="skip the plots")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument("--trust-checkpoint", action="store_true",
                        help="allow pickled content in the agent files (an older run's "
                             "statistics, SB3 fields that cannot be read as data): it runs "
                             "code from the files, so only for files you trust like code")


def run(args: argparse.Namespace) -> int:
    from washout_gym.train.evaluation import evaluate

    res = evaluate(args.agents, split=args.split, scenarios=args.scenarios, seeds=args.seeds,
                   env_config=args.config, output=args.output,
                   plot_scenario=args.plot_scenario, plots=not args.no_plots,
                   progress=not args.no_progress, trust_checkpoint=args.trust_checkpoint,
                   command="washout-gym " + " ".join(shlex.quote(a) for a in sys.argv[1:])
                   if sys.argv and sys.argv[0].endswith("washout-gym") else None)
    print(f"report: {res['report']}")
    print(res["headline"])
    return 0

