"""``washout-gym experiment``: the whole comparison end to end.

1. static tuning (CMA-ES, ``--tune-config``) on the training scenarios;
2. training (``--train-config``) once per seed of ``--seeds``;
3. evaluation of the reference drive, the tuned vector and every trained model on the
   ``--split`` (held-out by default) scenarios, writing ``--output`` (report.md, results.csv,
   plots), then printing the report's path and headline table.

``make demo`` and ``make experiment`` are this command with different configs.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tune-config", default="tune/spms.yaml")
    parser.add_argument("--train-config", nargs="+", default=["train/ppo.yaml"],
                        help="one or more train configs; each is trained once per seed, its "
                             "runs named <config stem>_s<seed>")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0],
                        help="training seeds (one run each)")
    parser.add_argument("--total-timesteps", type=int, default=None,
                        help="training budget per seed (overrides the train config)")
    parser.add_argument("--tune-budget", type=int, default=None,
                        help="tuner evaluations (overrides the tune config)")
    parser.add_argument("--runs", default="runs/experiment",
                        help="folder of the tuner output and the training runs")
    parser.add_argument("--output", default="results/experiment", help="results folder")
    parser.add_argument("--split", default="heldout", choices=["heldout", "validation"])
    parser.add_argument("--eval-seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--skip-existing", action="store_true",
                        help="reuse a finished tuner output / training run found in --runs")
    parser.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    from washout_gym.train.evaluation import evaluate
    from washout_gym.train.training import read_train_config, train
    from washout_gym.train.tuning import read_tune_config, run_tuning

    t0 = time.perf_counter()
    runs = Path(args.runs)
    progress = not args.no_progress
    tune_cfg = read_tune_config(args.tune_config, output=str(runs / "tuned"),
                                budget=args.tune_budget)
    best_json = runs / "tuned" / "best.json"
    if not (args.skip_existing and best_json.is_file()):
        print(f"[1/3] static tuning ({tune_cfg.budget} evaluations) -> {best_json}",
              flush=True)
        res = run_tuning(tune_cfg, progress=progress)
        if res.interrupted:
            return 130
        print(f"      training score {res.best_score:.5g} (reference {res.reference_score:.5g})"
              f", {res.seconds:.0f} s", flush=True)
    if not (runs / "tuned" / "washout.yaml").is_file():
        from washout_gym.train.cmd_tune import _export

        _export(str(best_json))
    agents = ["reference", f"tuned=tuned:{best_json}"]
    for train_config in args.train_config:
        stem = Path(train_config).stem
        for seed in args.seeds:
            cfg = read_train_config(train_config, seed=seed,
                                    tuned_reference=str(runs / "tuned" / "washout.yaml"),
                                    output=str(runs / f"{stem}_s{seed}"),
                                    total_timesteps=args.total_timesteps)
            done = (Path(cfg.output) / "best.zip").is_file() and \
                (Path(cfg.output) / "state.json").is_file()
            if not (args.skip_existing and done):
                print(f"[2/3] training {stem} seed {seed} ({cfg.total_timesteps} steps) -> "
                      f"{cfg.output}", flush=True)
                tr = train(cfg, progress=progress)
                if tr.interrupted:
                    return 130
                print(f"      {tr.steps_per_second:.0f} steps/s, {tr.seconds:.0f} s; best "
                      f"validation return {tr.best_score:.5g} at step {tr.best_step}",
                      flush=True)
            agents.append(f"{stem}_s{seed}={cfg.algo}:{cfg.output}")
    print(f"[3/3] evaluating {len(agents)} agents on the {args.split} split -> {args.output}",
          flush=True)
    command = "washout-gym experiment " + " ".join(shlex.quote(a) for a in sys.argv[2:]) \
        if len(sys.argv) > 1 and sys.argv[1] == "experiment" else None
    ev = evaluate(agents, split=args.split, seeds=args.eval_seeds, output=args.output,
                  progress=progress, command=command)
    print(f"\nreport: {ev['report']}  ({time.perf_counter() - t0:.0f} s in all)")
    print(ev["headline"])
    return 0

