"""``washout-gym evaluate``: every agent on the same scenarios and seeds -> results folder
(``results.csv``, ``report.md``, plots)."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from washout_gym.envs.config.env import SPLITS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options: agents, scenarios (split or names), seeds, env and scenario configs,
    output folder, plots."""
    parser.add_argument("--agents", nargs="+", required=True, metavar="SPEC",
                        help="agents as [NAME=]KIND[:PATH], KIND in reference, still, tuned "
                             "(static), oracle, context, policy, ppo, sac, td3, mpc, "
                             "mpc_preview; PATH a tuner best.json, an oracle file (tune "
                             "--oracle), a context or policy file (fit-context, tune --policy), "
                             "an SB3 .zip or a run folder (its best.zip), an MPC settings YAML "
                             "(optional; docs/physics.md 9.7). The reference drive is always "
                             "evaluated; anchors are named reference, still..., tuned..., "
                             "oracle... E.g. still "
                             "tuned:runs/tune/spms/best.json oracle:docs/results/agents/"
                             "oracle.json ppo:runs/train/ppo")
    parser.add_argument("--split", default=None,
                        choices=SPLITS,
                        help="scenario split to evaluate on (default heldout, unless "
                             "--scenarios or --recordings are given)")
    parser.add_argument("--scenarios", nargs="+", default=None, metavar="NAME",
                        help="scenario names of the library (with --split: in addition)")
    parser.add_argument("--recordings", nargs="+", default=(), metavar="FILE",
                        help="your own recordings (CSV / NPZ, docs/recordings.md), each one "
                             "episode, its family from its '# family:' line (default "
                             "'recordings'); with --split / --scenarios: in addition")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0],
                        help="reset seeds; every agent runs every scenario with each")
    parser.add_argument("--config", default="pkg:env/spms.yaml",
                        help="env config every agent is evaluated in (default %(default)s)")
    parser.add_argument("--scenario-config", default=None, metavar="CONFIG",
                        help="scenario library config the split and names come from (e.g. "
                             "one made by `scenarios import --into`; default: the env "
                             "config's scenarios.config)")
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
    """Evaluate every agent on the same scenarios and seeds, write the results folder and print the
    report's path and headline table. Exit status 0."""
    from washout_gym.envs.util.errors import InputError
    from washout_gym.envs.util.io import folder_in_use
    from washout_gym.envs.util.text import show
    from washout_gym.train.common.prerequisites import require_agent_files
    from washout_gym.train.common.run_config import EnvSpec
    from washout_gym.train.evaluation import report
    from washout_gym.train.evaluation.evaluation import evaluate

    require_agent_files(args.agents)
    env_config: str | EnvSpec = args.config
    if args.scenario_config is not None:
        library = Path(args.scenario_config)
        env_config = EnvSpec(args.config, {"scenarios": {
            "config": str(library.resolve()) if library.is_file() else args.scenario_config}})
    # one evaluation at a time per results folder: a second one into the same --output is
    # refused at once instead of interleaving its files with the first's
    with folder_in_use(args.output, "results folder", InputError):
        res = evaluate(args.agents, split=args.split, scenarios=args.scenarios,
                       seeds=args.seeds, env_config=env_config, output=args.output,
                       recordings=args.recordings, plot_scenario=args.plot_scenario,
                       plots=not args.no_plots, progress=not args.no_progress,
                       trust_checkpoint=args.trust_checkpoint,
                       command="washout-gym " + " ".join(shlex.quote(a) for a in sys.argv[1:])
                       if sys.argv and sys.argv[0].endswith("washout-gym") else None)
        paths = report.write(res, args.output, plots=not args.no_plots)
    print(f"report: {show(paths['report'])}")
    print(paths["headline"])
    return 0

