"""``washout-gym tune``: CMA-ES static tuning of the washout on the training scenarios.

Usage::

    washout-gym tune [--config tune/spms.yaml] [--objective headline] [--budget N]
                     [--output DIR [--overwrite]]   # DIR holding a tuning: only with --overwrite
    washout-gym tune --bank family|channel-band      # K vectors, one per context -> bank.json
    washout-gym tune --oracle heldout --output docs/results/agents/oracle.json
                                                     # the per-scenario upper bound
    washout-gym tune --export-washout BEST_JSON      # the tuned set as a washout file
    washout-gym tune --front 1 3 10 [--start BEST_JSON]
                                                     # the static Pareto front over the
                                                     # limit-use penalty weight -> front/
    washout-gym tune --policy tune/policy.yaml [--generations N] [--seed S]
                     [--resume | --overwrite]
                                                     # closed-loop policy search around the
                                                     # tuned vector -> policy.json
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from washout_gym.envs.config.env import SPLITS
from washout_gym.envs.util.errors import ConfigError, InputError
from washout_gym.envs.util.io import folder_in_use
from washout_gym.train.tuning.static import (
    BANK_CONTEXTS,
    OBJECTIVES,
    read_tune_config,
    run_front,
    run_tuning,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options: tune config, objective, budget, bank, oracle, export, seed, output."""
    parser.add_argument("--config", default="pkg:tune/spms.yaml",
                        help="tune config (a path or a shipped name under configs/; default "
                             "%(default)s)")
    parser.add_argument("--output", default=None,
                        help="output folder (overrides the config); with --oracle, the "
                             "oracle file")
    parser.add_argument("--budget", type=int, default=None,
                        help="objective evaluations per vector (overrides the config; with "
                             "--oracle, per scenario, default 240)")
    parser.add_argument("--seed", type=int, default=None, help="CMA-ES seed (overrides)")
    parser.add_argument("--objective", choices=list(OBJECTIVES), default=None,
                        help="return: mean episode return; headline: the evaluation's macro "
                             "mean log-ratio vs the reference (overrides the config)")
    parser.add_argument("--bank", choices=list(BANK_CONTEXTS), default=None,
                        help="tune one vector per family or per dominant channel and band of "
                             "the TRAINING scenarios, written as one bank.json")
    parser.add_argument("--oracle", default=None, metavar="SPLIT",
                        choices=SPLITS,
                        help="build the per-scenario oracle (an upper bound, tuned on the "
                             "scenarios of SPLIT themselves) as an oracle agent file")
    parser.add_argument("--scenarios", nargs="+", default=None, metavar="NAME",
                        help="with --oracle: these scenarios instead of the split")
    parser.add_argument("--scenario-config", default=None, metavar="CONFIG",
                        help="with --oracle: the scenario library (default: the env "
                             "config's), e.g. one holding your recordings")
    parser.add_argument("--env-config", default="pkg:env/spms.yaml",
                        help="with --oracle: the env the evaluation runs (the oracle tunes "
                             "its static twin; default %(default)s)")
    parser.add_argument("--population", type=int, default=None,
                        help="candidates per generation (overrides; --oracle default 8)")
    parser.add_argument("--start", nargs="*", default=[], metavar="BEST_JSON",
                        help="with --oracle: static vectors (tune outputs) each scenario's "
                             "search starts from if better than the reference (the oracle is "
                             "then never worse than them); with a front: the one vector "
                             "tuned by this config at its own limit_weight (else tuned now)")
    parser.add_argument("--limit-weight", type=float, default=None, metavar="W",
                        help="headline objective: weight of the macro mean limit use "
                             "(envs/limits.py; log-ratio per unit of limit use; overrides "
                             "the config's limit_weight, default 0)")
    parser.add_argument("--front", nargs="+", type=float, default=None, metavar="W",
                        help="tune the static Pareto front: one vector per limit weight W "
                             "(overrides the config's front.weights) into <output>/front/")
    parser.add_argument("--front-budget", type=int, default=None, metavar="N",
                        help="evaluations per front point (overrides front.budget)")
    parser.add_argument("--cache", nargs="*", default=[], metavar="ORACLE_JSON",
                        help="with --oracle: other oracle files whose up-to-date entries are "
                             "reused")
    parser.add_argument("--policy", default=None, metavar="CONFIG",
                        help="closed-loop policy search (train/tuning/policy_search.py): a linear "
                             "policy around the tuned vector by CMA-ES, selected on "
                             "validation, e.g. tune/policy.yaml -> <output>/policy.json")
    parser.add_argument("--generations", type=int, default=None, metavar="N",
                        help="with --policy: CMA-ES generations (overrides the config)")
    output_folder = parser.add_mutually_exclusive_group()  # continue, or replace
    output_folder.add_argument("--resume", action="store_true",
                               help="with --policy: continue the search in the output folder "
                                    "from <output>/checkpoint.json")
    output_folder.add_argument("--overwrite", action="store_true",
                               help="replace the tuning (or bank, front, policy search) the "
                                    "output folder already holds; without it, a folder "
                                    "holding one is refused, and a folder holding another "
                                    "command's output (e.g. a training run) is refused "
                                    "always; either way the config is validated before "
                                    "anything is written (not with --resume)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--export-washout", default=None, metavar="BEST_JSON",
                        help="no tuning: write washout.yaml (the tuned set as a washout "
                             "parameter file, usable as an env config's reference) next to "
                             "an existing best.json")


def run(args: argparse.Namespace) -> int:
    """Tune a static vector or bank (or build an oracle, or export a washout file) and print the
    result's path and score; exit status 0, or 130 when interrupted."""
    if args.export_washout:
        return _export(args.export_washout)
    if args.oracle:
        return _oracle(args)
    if args.policy:
        return _policy(args)
    cfg = read_tune_config(args.config, output=args.output, budget=args.budget,
                           seed=args.seed, objective=args.objective, bank=args.bank,
                           population=args.population, limit_weight=args.limit_weight,
                           front=args.front)
    # one tuning at a time per output folder: a second one into the same --output is refused
    # at once instead of leaving one run's config.yaml beside the other's best.json
    with folder_in_use(cfg.output, "tuning output folder", InputError):
        if args.front is not None or args.front_budget is not None:
            return _front(cfg, args)
        res = run_tuning(cfg, progress=not args.no_progress, overwrite=args.overwrite)
    if cfg.bank != "none":
        print(f"bank of static vectors ({cfg.bank}): {res.agent_path}")
        print(f"  {res.seconds:.1f} s; history: {res.agent_path.parent / 'history.csv'}")
    else:
        print(f"tuned static vector: {res.agent_path}")
        if cfg.objective == "return":
            print(f"  training score (mean episode return): {res.best_score:.6g} (reference "
                  f"drive {res.reference_score:.6g}, "
                  f"{return_change(res.best_score, res.reference_score)})")
        else:
            print(f"  training headline (macro mean log-ratio vs the reference drive): "
                  f"{-res.best_score:.4f}, i.e. {100 * math.expm1(-res.best_score):+.1f} %")
        print(f"  evaluations: {res.history[-1]['evaluations'] if res.history else 1}, "
              f"{res.seconds:.1f} s; history: {res.agent_path.parent / 'history.csv'}")
    if res.interrupted:
        print("interrupted: the best vectors so far were saved")
        return 130
    return 0


def return_change(best: float, reference: float) -> str:
    """The tuned return ``best`` against the reference drive's ``reference``: the change in
    percent of the reference's magnitude, or, when the reference scores 0 (no percent
    exists), the absolute difference and why there is no percent."""
    if reference == 0.0:
        return f"{best - reference:+.6g} absolute; % n/a: the reference scores 0"
    return f"{100 * (best - reference) / abs(reference):+.1f} %"


def _front(cfg: Any, args: argparse.Namespace) -> int:
    from dataclasses import replace

    if args.front_budget is not None:
        if args.front_budget < 2:
            raise ConfigError(f"--front-budget {args.front_budget}: expected at least 2 "
                              f"evaluations per point")
        cfg = replace(cfg, front=replace(cfg.front, budget=args.front_budget))
    if len(args.start) > 1:
        raise ConfigError(f"--start: one BEST_JSON with a front, got {len(args.start)}")
    res = run_front(cfg, start=args.start[0] if args.start else None,
                    progress=not args.no_progress, overwrite=args.overwrite)
    print(f"static Pareto front ({len(res.points)} points, training split): "
          f"{res.folder / 'front.csv'}  ({res.seconds:.0f} s)")
    print("  limit weight | training headline | limit use L | envelope hits/min | "
          "guarded steps/min")
    for p in res.points:
        print(f"  {p['weight']:>12g} | {100 * p['headline']:+16.1f} % | {p['limit_use']:11.4f} | "
              f"{p['envelope_hits_per_min']:17.1f} | {p['guarded_steps_per_min']:17.1f}")
    return 130 if res.interrupted else 0


def _oracle(args: argparse.Namespace) -> int:
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.train.common.run_config import EnvSpec
    from washout_gym.train.tuning.oracle import OracleConfig, build_oracle, start_vectors

    spec = EnvSpec(args.env_config, {"scenarios": {"config": args.scenario_config}}
                   if args.scenario_config else {})
    lib = ScenarioLibrary.from_config(spec.build().scenario_config)
    names = args.scenarios or lib.names(args.oracle)
    defaults = OracleConfig()
    tuner = OracleConfig(budget=args.budget or defaults.budget,
                         population=args.population or defaults.population,
                         seed=defaults.seed if args.seed is None else args.seed,
                         limit_weight=args.limit_weight or 0.0,
                         starts=start_vectors(args.start,
                                              [p.name for p in spec.build().action]))
    out = args.output or f"runs/oracle/{args.oracle}.json"
    res = build_oracle(spec, names, out, tuner, caches=args.cache,
                       progress=not args.no_progress)
    print(f"oracle (an upper bound, tuned on the {args.oracle} scenarios themselves): "
          f"{res.path}")
    print(f"  {len(res.tuned)} scenarios tuned ({tuner.budget} evaluations each, population "
          f"{tuner.population}) in {res.seconds:.1f} s, {len(res.reused)} up to date")
    return 130 if res.interrupted else 0


def _policy(args: argparse.Namespace) -> int:
    from washout_gym.train.tuning.policy_search import read_policy_config, run_policy_search

    if args.generations is not None and args.generations < 1:
        raise ConfigError(f"--generations {args.generations}: expected at least 1")
    cfg = read_policy_config(args.policy, output=args.output, seed=args.seed,
                             generations=args.generations, population=args.population)
    with folder_in_use(cfg.output, "policy search output folder", InputError):
        res = run_policy_search(cfg, progress=not args.no_progress, resume=args.resume,
                                overwrite=args.overwrite)
    print(f"policy (closed-loop search, selected on validation at generation "
          f"{res.generation}): {res.agent_path}")
    for label, now, base in (("training", res.train, res.base_train),
                             ("validation", res.validation, res.base_validation)):
        print(f"  {label}: headline {100 * math.expm1(now['headline_log']):+.1f} % (base "
              f"{100 * math.expm1(base['headline_log']):+.1f} %), objective "
              f"{now['objective']:.4f} (base {base['objective']:.4f}), envelope hits/min "
              f"{now['envelope_per_min']:.1f} (base {base['envelope_per_min']:.1f}), guarded "
              f"steps/min {now['guarded_per_min']:.1f} (base {base['guarded_per_min']:.1f})")
    print("  (base: the zero policy a = 0, the vector the env is centred on, e.g. tuned)")
    print(f"  {len(res.history)} generations, {res.seconds:.0f} s; population scorer "
          f"{res.member_steps_per_s:,.0f} member-sim-steps/s")
    if res.interrupted:
        print("interrupted: the selected policy so far was saved (resume with --resume)")
        return 130
    return 0


def _export(best_json: str) -> int:
    from washout_gym.train.tuning.static import export_washout

    print(f"washout parameter file: {export_washout(best_json)}")
    return 0
