"""``washout-gym soak``: a long run with random actions over random scenarios, every physics
step checked independently (the run and its checks: :mod:`washout_gym.train.diagnostics.soak`).

Exit status: 0 when ``exact+guard`` (if run) has zero violations, no non-finite value and
resident memory growth below ``--max-rss-growth-mb``; 1 otherwise.
"""

from __future__ import annotations

import argparse
import json

from washout_gym.train.diagnostics.soak import CONFIGS


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command's options: physics steps, members, limiter configurations, scenarios, actions,
    seed, memory-growth bound, output."""
    p.add_argument("--physics-steps", type=int, default=1_000_000,
                   help="sim steps per configuration, members x steps (default %(default)s)")
    p.add_argument("--envs", type=int, default=64,
                   help="members of the native batch (default %(default)s)")
    p.add_argument("--configs", nargs="+", choices=list(CONFIGS), default=list(CONFIGS),
                   help="configurations to run (default: all three)")
    p.add_argument("--split", default="all",
                   help="scenario split the episodes are drawn from (default %(default)s)")
    p.add_argument("--scenarios", nargs="+", default=None,
                   help="explicit scenario names (instead of --split)")
    p.add_argument("--seed", type=int, default=0, help="seed of scenarios and actions")
    p.add_argument("--actions", choices=["random", "zero"], default="random",
                   help="random: uniform in [-1, 1] every decision (default); zero: the "
                        "reference drive (a = 0), for comparison")
    p.add_argument("--max-rss-growth-mb", type=float, default=50.0,
                   help="largest resident-memory growth of a run counted as flat [MB]")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.add_argument("--output", default=None,
                   help="also write the results as JSON to this file (atomically)")
    p.add_argument("--no-progress", action="store_true", help="no progress report")


def run(args: argparse.Namespace) -> int:
    """Run the soak for each configuration and print the table and the exact+guard checks; exit
    status 0 when they all pass, else 1."""
    from washout_gym.envs.util.errors import InputError
    from washout_gym.train.diagnostics.soak import checks, format_table, soak, to_json

    if args.physics_steps < 1 or args.envs < 1:
        raise InputError("--physics-steps and --envs must be positive integers")
    scenarios = ({"names": list(args.scenarios)} if args.scenarios
                 else {"split": args.split, "names": []})
    what = ("random actions in [-1, 1] every decision" if args.actions == "random"
            else "zero actions (the reference drive)")
    print(f"soak: {args.physics_steps:,d} physics steps per configuration, {args.envs} "
          f"members, {what}, scenarios "
          f"{scenarios.get('names') or 'split ' + repr(args.split)}, seed {args.seed}",
          flush=True)
    results = [soak(c, args.physics_steps, args.envs, args.seed, scenarios,
                    progress=not (args.json or args.no_progress), actions=args.actions)
               for c in args.configs]
    print(format_table(results))
    ok = True
    for r in results:
        if r.config != "exact+guard":
            continue
        for what, passed in checks(r, args.max_rss_growth_mb).items():
            print(f"{'PASS' if passed else 'FAIL'}: exact+guard: {what}")
            ok &= passed
    data = {"physics_steps": args.physics_steps, "envs": args.envs, "seed": args.seed,
            "actions": args.actions, "scenarios": scenarios, "ok": ok,
            "results": [to_json(r) for r in results]}
    if args.output:
        from washout_gym.agents.io import atomic_write_json

        atomic_write_json(args.output, data)
    if args.json:
        print(json.dumps(data))
    return 0 if ok else 1
