"""``washout-gym evaluate``: every agent on the same scenarios and seeds -> results folder
(``results.csv``, ``report.md``, plots)."""

from __future__ import annotations

import argparse
import shlex
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--agents", nargs="+", required=True, metavar="SPEC",
                        help="agents as [NAME=]KIND[:PATH], KIND in reference, still, tuned "
                             "(static), oracle, ppo, sac, td3; PATH a tuner best.json, an "
                             "oracle file (tune --oracle), an SB3 .zip or a run folder (its "
                             "best.zip). The reference drive is always evaluated; anchors are "
                             "named reference, still..., tuned..., oracle... E.g. still "
                             "tuned:runs/tune/spms/best.json oracle:docs/results/agents/"
                             "oracle.json ppo:runs/train/ppo")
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


def run(args: argparse.Namespace) -> int:
    from washout_gym.train import report
    from washout_gym.train.evaluation import evaluate

    res = evaluate(args.agents, split=args.split, scenarios=args.scenarios, seeds=args.seeds,
                   env_config=args.config, plot_scenario=args.plot_scenario,
                   plots=not args.no_plots, progress=not args.no_progress,
                   command="washout-gym " + " ".join(shlex.quote(a) for a in sys.argv[1:])
                   if sys.argv and sys.argv[0].endswith("washout-gym") else None)
    paths = report.write(res, args.output, plots=not args.no_plots)
    print(f"report: {paths['report']}")
    print(paths["headline"])
    return 0

