"""``washout-gym experiment``: the whole comparison end to end, into one results folder.

The options become an :class:`~washout_gym.train.experiment.pipeline.ExperimentConfig`; the work
(tune, front, train, context, oracle, evaluate) is
:func:`~washout_gym.train.experiment.pipeline.run_experiment`, whose docstring lists the steps.
The evaluated agents are listed in ``<output>/agents.txt`` with paths relative to the working
directory (run it from the repository root), so that ``washout-gym evaluate --agents $(cat
<output>/agents.txt)`` re-evaluates them. ``make experiment`` and ``make demo`` are this command.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from washout_gym.envs.config.env import SCENARIO_SPLITS

if TYPE_CHECKING:
    from washout_gym.train.experiment.pipeline import ExperimentConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options: tuning, training and context-agent configs, seeds, oracle settings,
    split, run and output folders."""
    parser.add_argument("--tune-config", default="pkg:tune/spms.yaml")
    parser.add_argument("--train-config", nargs="*", default=[],
                        help="train configs (none by default: anchors only); each is trained "
                             "once per seed, its runs named <config stem>_s<seed>")
    parser.add_argument("--context", nargs="?", const="pkg:washout/bank_channel_band.json",
                        default=None, metavar="BANK_JSON",
                        help="also fit a context agent per seed (washout-gym fit-context) on "
                             "this bank (default: the shipped bank) and evaluate it")
    parser.add_argument("--forecast", nargs="?", const="pkg:tune/forecast.yaml", default=None,
                        metavar="FIT_CONFIG",
                        help="also fit the causal MPC's learned cue forecast (washout-gym "
                             "fit-forecast) on this config (default: the shipped "
                             "pkg:tune/forecast.yaml) and evaluate the MPC with prediction: "
                             "adaptive on it as mpc_adaptive")
    parser.add_argument("--policy-config", nargs="*", default=[],
                        help="closed-loop policy-search configs (washout-gym tune --policy; "
                             "none by default), each searched once per seed, its policies "
                             "named <config stem>_s<seed>")
    parser.add_argument("--policy-generations", type=int, default=None,
                        help="CMA-ES generations per policy search (overrides the configs)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0],
                        help="training seeds (one run each)")
    parser.add_argument("--config-seeds", action="append", default=[], metavar="STEM=S,S,...",
                        help="seeds of the train / policy config named STEM instead of "
                             "--seeds (repeatable), e.g. tuned_ppo=0,1,2,3,4")
    parser.add_argument("--centre-on-tuned", nargs="+", default=[], metavar="STEM",
                        help="the train / policy configs of these stems act around this run's "
                             "tuned vector (their env.overrides.reference: "
                             "<agents-dir>/tuned.json), e.g. policy tuned_ppo")
    parser.add_argument("--total-timesteps", type=int, default=None,
                        help="training budget per seed (overrides the train config; as "
                             "`washout-gym train --total-timesteps`: at least one PPO "
                             "rollout, more than SAC / TD3's learning_starts)")
    parser.add_argument("--tune-budget", type=int, default=None,
                        help="tuner evaluations (overrides the tune config)")
    parser.add_argument("--runs", default="runs/experiment",
                        help="folder of the tuner output and the training runs")
    parser.add_argument("--output", default="results/experiment", help="results folder")
    parser.add_argument("--agents-dir", default=None,
                        help="where the evaluated agents are copied (default <output>/agents)")
    parser.add_argument("--split", default="heldout",
                        choices=[s for s in SCENARIO_SPLITS if s != "train"],
                        help="the split evaluated (and the oracle built on; never the "
                             "training split the tuner and the agents learnt on)")
    parser.add_argument("--scenarios", nargs="+", default=None, metavar="NAME",
                        help="evaluate (and build the oracle on) these scenarios instead of "
                             "the split")
    parser.add_argument("--eval-seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--env-config", default="pkg:env/spms.yaml",
                        help="the env every agent is evaluated in (default %(default)s)")
    parser.add_argument("--oracle-budget", type=int, default=None,
                        help="oracle CMA-ES evaluations per scenario (default 240)")
    parser.add_argument("--oracle-cache", nargs="*", default=[], metavar="ORACLE_JSON",
                        help="other oracle files whose up-to-date entries are reused (e.g. "
                             "docs/results/agents/oracle.json)")
    parser.add_argument("--oracle-start", nargs="*", default=None, metavar="BEST_JSON",
                        help="static vectors every oracle search starts from if better than "
                             "the reference (default: this run's tuned vector)")
    parser.add_argument("--no-oracle", action="store_true",
                        help="leave the oracle anchor out (no headroom column)")
    parser.add_argument("--skip-existing", action="store_true",
                        help="reuse a finished tuner output / training run found in --runs")
    parser.add_argument("--no-plots", action="store_true", help="skip the plots")
    parser.add_argument("--no-progress", action="store_true")


def parse_config_seeds(item: str) -> tuple[str, tuple[int, ...]]:
    """``STEM=S,S,...`` (a ``--config-seeds`` value) -> ``(STEM, seeds)``; a
    :class:`ConfigError` naming the value when it is malformed."""
    from washout_gym.envs.util.errors import ConfigError

    stem, eq, body = item.partition("=")
    try:
        seeds = tuple(int(x) for x in body.split(",")) if eq and body else ()
    except ValueError:
        seeds = ()
    if not stem or not seeds:
        raise ConfigError(f"--config-seeds {item!r}: expected STEM=S,S,... (distinct "
                          f"non-negative integers), e.g. tuned_ppo=0,1,2,3,4")
    return stem, seeds


def config_of(args: argparse.Namespace) -> ExperimentConfig:
    """The experiment the options describe (validated by :class:`ExperimentConfig`)."""
    from washout_gym.train.experiment.pipeline import ExperimentConfig

    return ExperimentConfig(
        tune_config=args.tune_config, train_configs=tuple(args.train_config),
        policy_configs=tuple(args.policy_config), policy_generations=args.policy_generations,
        config_seeds=tuple(parse_config_seeds(s) for s in args.config_seeds),
        centre_on_tuned=tuple(args.centre_on_tuned),
        context=args.context, forecast=args.forecast, seeds=tuple(args.seeds),
        total_timesteps=args.total_timesteps,
        tune_budget=args.tune_budget, runs=args.runs, output=args.output,
        agents_dir=args.agents_dir, split=args.split,
        scenarios=tuple(args.scenarios) if args.scenarios else None,
        eval_seeds=tuple(args.eval_seeds), env_config=args.env_config,
        oracle_budget=args.oracle_budget, oracle_cache=tuple(args.oracle_cache),
        oracle_start=tuple(args.oracle_start) if args.oracle_start is not None else None,
        oracle=not args.no_oracle, skip_existing=args.skip_existing, plots=not args.no_plots)


def run(args: argparse.Namespace) -> int:
    """Run the experiment; exit status 0, or 130 when interrupted."""
    from washout_gym.train.experiment.pipeline import run_experiment

    command = "washout-gym experiment " + " ".join(shlex.quote(a) for a in sys.argv[2:]) \
        if len(sys.argv) > 1 and sys.argv[1] == "experiment" else None
    res = run_experiment(config_of(args), progress=not args.no_progress, command=command)
    if res.interrupted:
        return 130
    out = Path(args.output)
    print(f"\nreport: {res.paths['report']}  ({res.seconds:.0f} s in all)")
    print(f"agents: {out / 'agents.txt'} (washout-gym evaluate --agents $(cat "
          f"{out / 'agents.txt'}))")
    print(res.paths["headline"])
    return 0
