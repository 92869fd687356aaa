"""``washout-gym experiment``: the whole comparison end to end, into one results folder.

1. static tuning (CMA-ES, ``--tune-config``) on the training scenarios -> the ``tuned``
   anchor; when the tune config has a ``front:``, the static Pareto front over the limit-use
   penalty weight (:func:`~washout_gym.train.tuning.static.run_front`, started from the tuned
   vector), each point evaluated as a static agent ``front_w<weight>``;
2. training (``--train-config``, none by default) once per seed of ``--seeds``, runs named
   ``<config stem>_s<seed>``; with ``--context [BANK]``, a context agent fitted per seed
   (``washout-gym fit-context``, ``context_s<seed>.json``);
3. the per-scenario ``oracle`` on the evaluated split (an upper bound;
   :mod:`washout_gym.train.tuning.oracle`; each scenario's search starts from the better of the
   reference and the tuned vector, so it bounds both), reusing every up-to-date entry of the
   agents folder's ``oracle.json`` and of ``--oracle-cache`` files;
4. evaluation of the anchors (``still``, ``reference``, ``tuned``, ``oracle``) and every
   trained model on the ``--split`` (held-out by default) scenarios, writing ``--output``
   (report.md, CSVs, plots).

The evaluated agents are copied into ``--agents-dir`` (default ``<output>/agents``: the tuned
vector as ``tuned.json``, the oracle as ``oracle.json``, each trained model's checkpoint,
statistics and env as a folder) and listed, one ``[NAME=]KIND[:PATH]`` spec per line with
paths relative to the working directory (run it from the repository root), in
``<output>/agents.txt``, so that ``washout-gym evaluate --agents $(cat <output>/agents.txt)``
re-evaluates them. ``make experiment`` and ``make demo`` are this command.
"""

from __future__ import annotations

import argparse
import math
import shlex
import shutil
import sys
import time
from pathlib import Path

from washout_gym.envs.config.env import SCENARIO_SPLITS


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
    parser.add_argument("--seeds", nargs="+", type=int, default=[0],
                        help="training seeds (one run each)")
    parser.add_argument("--total-timesteps", type=int, default=None,
                        help="training budget per seed (overrides the train config)")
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


def _tune(args: argparse.Namespace, runs: Path, agents_dir: Path, progress: bool) -> Path:
    from washout_gym.train.tuning.static import read_tune_config, run_tuning

    tune_cfg = read_tune_config(args.tune_config, output=str(runs / "tuned"),
                                budget=args.tune_budget)
    best_json = runs / "tuned" / "best.json"
    if not (args.skip_existing and best_json.is_file()):
        print(f"[1/4] static tuning ({tune_cfg.budget} evaluations, objective "
              f"{tune_cfg.objective}) -> {best_json}", flush=True)
        res = run_tuning(tune_cfg, progress=progress)
        if res.interrupted:
            raise KeyboardInterrupt
        if tune_cfg.objective == "headline":
            print(f"      training headline {100 * math.expm1(-res.best_score):+.1f} % vs the "
                  f"reference, {res.seconds:.0f} s", flush=True)
        else:
            print(f"      training score {res.best_score:.5g} (reference "
                  f"{res.reference_score:.5g}), {res.seconds:.0f} s", flush=True)
    if not (runs / "tuned" / "washout.yaml").is_file():
        from washout_gym.train.tuning.static import export_washout

        export_washout(best_json)
    dest = agents_dir / "tuned.json"
    shutil.copyfile(best_json, dest)
    return dest


def _front(args: argparse.Namespace, runs: Path, agents_dir: Path, tuned: Path,
           progress: bool) -> list[str]:
    """The static Pareto front of the tune config (none without ``front:``), its agent files
    copied into ``<agents_dir>/front/``; the specs of its points other than the tuned
    vector."""
    import json

    from washout_gym.train.experiment.copies import relative
    from washout_gym.train.tuning.static import front_name, read_tune_config, run_front

    cfg = read_tune_config(args.tune_config, output=str(runs / "tuned"),
                           budget=args.tune_budget)
    if not cfg.front.weights:
        return []
    src = runs / "tuned" / "front"
    done = src / "front.json"
    want = sorted(set(cfg.front.weights) | {cfg.limit_weight})
    have = []
    if args.skip_existing and done.is_file():
        have = sorted(p["weight"] for p in json.loads(done.read_text())["points"])
    if have != want:
        print(f"[1/4] static Pareto front: limit weights {list(cfg.front.weights)}, "
              f"{cfg.front.budget or cfg.budget} evaluations each -> {src}", flush=True)
        res = run_front(cfg, start=runs / "tuned" / "best.json", progress=progress)
        if res.interrupted:
            raise KeyboardInterrupt
        print(f"      {len(res.points)} points in {res.seconds:.0f} s", flush=True)
    dest = agents_dir / "front"
    dest.mkdir(parents=True, exist_ok=True)
    specs = []
    for p in json.loads(done.read_text())["points"]:
        if p["weight"] == cfg.limit_weight:
            continue  # the tuned anchor is the front's point at the config's weight
        shutil.copyfile(src / p["agent"], dest / p["agent"])
        specs.append(f"{front_name(p['weight'])}=static:{relative(dest / p['agent'])}")
    for f in ("front.json", "front.csv"):
        shutil.copyfile(src / f, dest / f)
    return specs


def run(args: argparse.Namespace) -> int:
    """Tune the static vector, train and fit the requested agents, build the oracle (unless
    ``--no-oracle``), then evaluate anchors and agents into the results folder; exit status 0, or
    130 when interrupted."""
    from washout_gym.train.common.run_config import EnvSpec
    from washout_gym.train.evaluation import report
    from washout_gym.train.evaluation.evaluation import evaluate
    from washout_gym.train.experiment.copies import relative

    t0 = time.perf_counter()
    runs = Path(args.runs)
    out = Path(args.output)
    agents_dir = Path(args.agents_dir) if args.agents_dir else out / "agents"
    agents_dir.mkdir(parents=True, exist_ok=True)
    progress = not args.no_progress
    try:
        tuned = _tune(args, runs, agents_dir, progress)
        front = _front(args, runs, agents_dir, tuned, progress)
    except KeyboardInterrupt:
        return 130
    specs = ["still", "reference", f"tuned=tuned:{relative(tuned)}", *front]
    for train_config in args.train_config:
        spec = _train(args, train_config, runs, agents_dir, progress)
        if spec is None:
            return 130
        specs.extend(spec)
    env = EnvSpec(args.env_config)
    if args.context:
        from washout_gym.train.learning.context import ContextFitConfig, fit_context

        for seed in args.seeds:
            dest = agents_dir / f"context_s{seed}.json"
            print(f"[2/4] fitting a context agent on the bank {args.context}, seed {seed} -> "
                  f"{dest}", flush=True)
            fit = fit_context(ContextFitConfig(bank=args.context, env=args.env_config,
                                               seed=seed), dest, progress=progress)
            print(f"      validation headline {100 * fit.validation_headline:+.1f} %, "
                  f"{fit.seconds:.0f} s", flush=True)
            specs.append(f"context_s{seed}=context:{relative(dest)}")
    if not args.no_oracle:
        from washout_gym.envs.scenarios import ScenarioLibrary
        from washout_gym.train.tuning.oracle import OracleConfig, build_oracle, start_vectors

        names = args.scenarios or ScenarioLibrary.from_config(
            env.build().scenario_config).names(args.split)
        starts = start_vectors(args.oracle_start if args.oracle_start is not None
                               else [tuned], [p.name for p in env.build().action])
        tuner = OracleConfig(**({"budget": args.oracle_budget} if args.oracle_budget else {}),
                             starts=starts)
        print(f"[3/4] oracle on the {len(names)} evaluated scenarios ({tuner.budget} "
              f"evaluations each) -> {agents_dir / 'oracle.json'}", flush=True)
        o = build_oracle(env, names, agents_dir / "oracle.json", tuner,
                         caches=args.oracle_cache, progress=progress)
        print(f"      {len(o.tuned)} tuned in {o.seconds:.0f} s, {len(o.reused)} up to date",
              flush=True)
        if o.interrupted:
            return 130
        specs.append(f"oracle=oracle:{relative(o.path)}")
    print(f"[4/4] evaluating {len(specs)} agents on the {args.split} split -> {out}",
          flush=True)
    command = "washout-gym experiment " + " ".join(shlex.quote(a) for a in sys.argv[2:]) \
        if len(sys.argv) > 1 and sys.argv[1] == "experiment" else None
    from washout_gym.envs.util.errors import InputError
    from washout_gym.envs.util.io import folder_in_use

    with folder_in_use(out, "results folder", InputError):  # one writer per results folder
        res = evaluate(specs, split=None if args.scenarios else args.split,
                       scenarios=args.scenarios, seeds=args.eval_seeds,
                       env_config=env, plots=not args.no_plots, progress=progress,
                       command=command)
        paths = report.write(res, out, plots=not args.no_plots)
    from washout_gym.agents.io import atomic_write_text

    atomic_write_text(out / "agents.txt", "\n".join(specs) + "\n")
    print(f"\nreport: {paths['report']}  ({time.perf_counter() - t0:.0f} s in all)")
    print(f"agents: {out / 'agents.txt'} (washout-gym evaluate --agents $(cat "
          f"{out / 'agents.txt'}))")
    print(paths["headline"])
    return 0


def _train(args: argparse.Namespace, train_config: str, runs: Path, agents_dir: Path,
           progress: bool) -> list[str] | None:
    """Train ``train_config`` once per seed; the specs of the copied models (None when
    interrupted)."""
    from washout_gym.train.experiment.copies import copy_sb3_run, relative
    from washout_gym.train.learning.training import read_train_config, train

    stem = Path(train_config).stem
    specs = []
    for seed in args.seeds:
        cfg = read_train_config(train_config, seed=seed,
                                tuned_reference=str(runs / "tuned" / "washout.yaml"),
                                output=str(runs / f"{stem}_s{seed}"),
                                total_timesteps=args.total_timesteps)
        done = (Path(cfg.output) / "best.zip").is_file() and \
            (Path(cfg.output) / "state.json").is_file()
        if not (args.skip_existing and done):
            print(f"[2/4] training {stem} seed {seed} ({cfg.total_timesteps} steps) -> "
                  f"{cfg.output}", flush=True)
            tr = train(cfg, progress=progress, overwrite=True)  # the experiment re-runs
            if tr.interrupted:
                return None
            print(f"      {tr.steps_per_second:.0f} steps/s, {tr.seconds:.0f} s; best "
                  f"validation score {tr.best_score:.5g} at step {tr.best_step}", flush=True)
        dest = copy_sb3_run(Path(cfg.output), agents_dir / f"{stem}_s{seed}")
        specs.append(f"{stem}_s{seed}={cfg.algo}:{relative(dest)}")
    return specs
