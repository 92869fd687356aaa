"""``washout-gym benchmark core|env|all``: throughput, printed beside Gymnasium's CartPole
measured in the same process (the logic: :mod:`washout_gym.train.diagnostics.benchmark`).

- ``core``: full-chain sim steps per second at batch sizes 1, 16, 256, 4096, beside
  ``CartPoleVectorEnv`` steps/s.
- ``stages``: the compiled step's cost per stage (SPMS emulation, guard, perception, sums, cue
  features, ...) in ns per member (:mod:`washout_gym.train.diagnostics.stage_profile`).
- ``env``: agent steps per second of the single env through ``gymnasium.make`` (beside
  ``CartPole-v1``) and of the native vector env at N = 1, 16, 256, 4096 with one thread, with
  all and with the default (``sim.threads: 0``, adaptive; beside ``CartPoleVectorEnv(N)``),
  random actions unless ``--actions constant``; and the env's share of an SB3 PPO training
  run with ``configs/train/ppo.yaml``'s setup. ``--busy K`` measures the single and vector
  figures a second time beside K busy processes (started and ended by the command) and
  shows both columns. ``--population K S``: the policy search's population scorer, K random
  linear policies x S scenarios (default 8 x 8; ``0 0`` skips it).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from typing import Any

from washout_gym.envs.util.errors import InputError
from washout_gym.train.diagnostics import benchmark as bm

MAX_SECONDS = 60.0
"""The longest ``--seconds`` a measurement takes [s] (every run measures it many times)."""

MAX_BATCH = 65536
"""The largest ``--batches`` size (a vector env of that many members holds ~0.5 GB)."""

MAX_REPEATS = 1000
"""The most ``--repeats``."""


def _max_busy() -> int:
    """The most ``--busy`` processes: four per core of this machine."""
    return 4 * (os.cpu_count() or 1)


def check_arguments(args: argparse.Namespace) -> None:
    """Refuse an option's value the command cannot measure with (:class:`InputError` naming
    the option, the value and what is allowed); ``--threads`` and ``--population`` are read
    where they are used."""
    def whole(name: str, value: int | None, lo: int, hi: int) -> None:
        if value is not None and not lo <= value <= hi:
            raise InputError(f"{name} takes a whole number from {lo} to {hi:,}, got {value}")

    for b in args.batches or []:
        whole("--batches", b, 1, MAX_BATCH)
    if not (math.isfinite(args.seconds) and 0.0 < args.seconds <= MAX_SECONDS):
        raise InputError(f"--seconds takes a number of seconds > 0 and <= {MAX_SECONDS:g}, got "
                         f"{args.seconds}")
    whole("--repeats", args.repeats, 1, MAX_REPEATS)
    whole("--busy", args.busy, 0, _max_busy())
    whole("--ppo-steps", args.ppo_steps, 0, 10**8)
    whole("--ppo-envs", args.ppo_envs, 1, MAX_BATCH)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The command's options."""
    p.add_argument("what", choices=["core", "env", "all", "stages", "routes"],
                   help="what to measure (stages: the compiled step's per-stage cost; "
                        "routes: probes of a lane layout, a prefetch, sincos and of two threads)")
    p.add_argument("--batches", type=int, nargs="+", default=None,
                   help="batch sizes / vector env sizes (default 1 16 256 4096)")
    p.add_argument("--threads", nargs="+", default=["1", "all", "default"],
                   help="thread counts of the vector env (sim.threads): numbers, 'all' (every "
                        "core) or 'default' (sim.threads: 0, one thread or all by measured "
                        "cost); default: 1 all default")
    p.add_argument("--busy", type=int, default=0, metavar="K",
                   help="also measure the single and vector envs beside K busy processes "
                        "(one core each; ended when the command ends); default 0")
    p.add_argument("--actions", choices=bm.ACTIONS, default="random",
                   help="random: a new seeded action every agent step (default); "
                        "constant: one seeded action held")
    p.add_argument("--seconds", type=float, default=1.5,
                   help="minimum wall time per measurement [s] (default 1.5)")
    p.add_argument("--repeats", type=int, default=2,
                   help="interleaved repeats of each pair, best kept (default 2)")
    p.add_argument("--ppo-steps", type=int, default=32768,
                   help="PPO timesteps for the env-share measurement (0 to skip)")
    p.add_argument("--ppo-config", default="pkg:train/ppo.yaml",
                   help="train config whose setup the PPO run uses (default train/ppo.yaml)")
    p.add_argument("--ppo-envs", type=int, default=None,
                   help="members of the PPO run (default: the config's n_envs, 64)")
    p.add_argument("--population", type=int, nargs=2, default=[8, 8], metavar=("K", "S"),
                   help="env: the policy search's population scorer with K random linear "
                        "policies x S scenarios (default 8 8; 0 0 to skip)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _threads(values: list[str]) -> list[int]:
    out = []
    for v in values:
        if v == "all":
            out.append(bm.max_threads())
        elif v == "default":
            out.append(0)
        elif v.isdigit() and 1 <= int(v) <= bm.max_threads():
            out.append(int(v))
        else:
            raise InputError(f"--threads takes whole numbers from 1 to {bm.max_threads()} (the "
                             f"threads numba has here), 'all' or 'default', got {v!r}")
    return list(dict.fromkeys(out))


def _print(result: dict[str, Any]) -> None:
    if "core" in result:
        print("physics core: full-chain sim steps/s (washout+limiter+base+perception+metrics)")
        print(f"{'batch':>6} {'threads':>7} {'washout-gym':>14} {'CartPoleVectorEnv':>18} "
              f"{'ratio':>8} {'guard steps':>12}")
        for r in result["core"]:
            print(f"{r['batch']:>6} {r['threads']:>7} {r['core_sim_steps_per_s']:>14,.0f} "
                  f"{r['cartpole_vector_steps_per_s']:>18,.0f} {r['ratio']:>8.3f} "
                  f"{100 * r['guard_fraction']:>11.1f}%")
    if "env" in result:
        _print_env(result["env"])


def _th(row: dict[str, Any]) -> str:
    """A vector row's thread count as the tables show it."""
    return "default" if row["threads"] == 0 else f"{row['threads']} thread" + \
        ("s" if row["threads"] > 1 else "")


def _print_compiled(rows: list[dict[str, Any]]) -> None:
    """Per size, the compiled call's own speedup and share of the step (where measured)."""
    for n in dict.fromkeys(r["num_envs"] for r in rows):
        for pre, what in (("", "free cores"), ("busy_", "beside the busy processes")):
            got = [r for r in rows if r["num_envs"] == n and f"{pre}compiled_share" in r]
            if got:
                print(f"  N = {n}, {what}: the compiled call alone vs 1 thread "
                      + ", ".join(f"{_th(r)} {r[pre + 'compiled_vs_one_thread']:.2f}x"
                                  for r in got)
                      + "; its share of the step "
                      + ", ".join(f"{_th(r)} {100 * r[pre + 'compiled_share']:.0f} %"
                                  for r in got))


def _print_env(e: dict[str, Any]) -> None:
    s = e["single"]
    busy = int(e.get("busy", 0))
    print(f"environment: agent steps/s ({s['actions']} actions; one agent step = "
          f"decision_interval/dt sim steps, 10 by default)")
    print(f"  single env via gym.make: {s['washout_agent_steps_per_s']:,.0f}   "
          f"CartPole-v1: {s['cartpole_steps_per_s']:,.0f}   ratio {s['ratio']:.4f}")
    if busy:
        print(f"  beside {busy} busy process(es): {s['busy_washout_agent_steps_per_s']:,.0f}"
              f"   CartPole-v1: {s['busy_cartpole_steps_per_s']:,.0f}   ratio "
              f"{s['busy_ratio']:.4f}")
    if "construction_s" in e:
        c = e["construction_s"]
        print(f"  building a vector env of {c['num_envs']} members: {c['cold']:.2f} s, again "
              f"in the same process {c['warm']:.2f} s (the scenarios memoised)")
    print(f"  (a pure compute kernel ran {e['cores_free']:.2f}x faster on all threads than "
          f"on one in this run: the ceiling of the thread speedups below"
          + (f"; {e['busy_cores_free']:.2f}x beside the busy processes)" if busy else ")"))
    paired = any("vs_one_thread" in r for r in e["vector"])
    head = (f"{'N':>6} {'threads':>7} {'washout-gym vector':>19} {'CartPoleVectorEnv':>18} "
            f"{'ratio':>8} {'us/member':>10} {'parallel':>8}")
    if paired:
        head += f" {'vs 1 thread':>11}"
    if busy:
        head += f" | {'busy: vector':>13} {'CartPole':>10} {'ratio':>8} {'us/member':>10} " \
                f"{'parallel':>8} {'vs 1 thread':>11}"
    print(head)
    for r in e["vector"]:
        th = "default" if r["threads"] == 0 else str(r["threads"])
        line = (f"{r['num_envs']:>6} {th:>7} {r['washout_agent_steps_per_s']:>19,.0f}"
                f" {r['cartpole_vector_steps_per_s']:>18,.0f} {r['ratio']:>8.4f} "
                f"{r['per_member_us']:>10.2f} {100 * r['parallel_fraction']:>7.0f}%")
        if paired:
            line += f" {r['vs_one_thread']:>10.2f}x" if "vs_one_thread" in r else f"{'':>12}"
        if busy:
            # with 1 among the thread counts (the interleaved slices); else blank
            vs = f"{r['busy_vs_one_thread']:>10.2f}x" if "busy_vs_one_thread" in r else \
                f"{'':>11}"
            line += (f" | {r['busy_washout_agent_steps_per_s']:>13,.0f} "
                     f"{r['busy_cartpole_vector_steps_per_s']:>10,.0f} {r['busy_ratio']:>8.4f} "
                     f"{r['busy_per_member_us']:>10.2f} "
                     f"{100 * r['busy_parallel_fraction']:>7.0f}% {vs}")
        print(line)
    _print_compiled(e["vector"])
    print(f"  (ratio, and vs 1 thread: the rates of {bm.SLICES[0]} interleaved slices of each "
          f"run and its peer, the order reversed every other slice, so that a change of the "
          f"machine's speed falls on both; the steps/s and us/member: the best of the "
          f"rounds)")
    if "parallel_region_us" in e:
        w = e["parallel_region_us"]
        print("  (an empty parallel region over all threads, after an idle gap of "
              + " / ".join(f"{float(k):g}" for k in w) + " us: "
              + " / ".join(f"{v:.1f}" for v in w.values())
              + " us, median: how soon the idle threads answer)")
    if "population" in e:
        q = e["population"]
        print(f"  policy-search population scorer ({q['population']} policies x "
              f"{q['scenarios']} scenarios = {q['members']} members, one agent step = "
              f"{q['sim_steps_per_agent_step']} sim steps): "
              f"{q['member_sim_steps_per_s']:,.0f} member sim steps/s, "
              f"{q['member_agent_steps_per_s']:,.0f} member agent steps/s, "
              f"CartPoleVectorEnv({q['members']}) {q['cartpole_vector_steps_per_s']:,.0f}, "
              f"ratio {q['ratio']:.4f} (interleaved; of the best rates "
              f"{q['ratio_of_best']:.4f})")
    if "ppo" in e:
        p = e["ppo"]
        print(f"  SB3 PPO ({int(p['timesteps'])} steps, {int(p['n_envs'])} members, native "
              f"batch): {p['timesteps_per_s']:,.0f} steps/s, env share "
              f"{100 * p['env_share']:.1f} % of wall time")
        if "env_step_back_to_back_us" in p:
            line = (f"    one env step ({int(p['n_envs'])} members): {p['env_step_us']:.0f} us in "
                    f"PPO's loop, {p['env_step_back_to_back_us']:.0f} us back to back with "
                    f"PPO's last actions")
            if "env_step_ipc" in p and "env_step_back_to_back_ipc" in p:
                line += (f"; main thread {p['env_step_instructions'] / 1e6:.2f} M / "
                         f"{p['env_step_back_to_back_instructions'] / 1e6:.2f} M instructions "
                         f"at {p['env_step_ipc']:.2f} / {p['env_step_back_to_back_ipc']:.2f} "
                         f"per cycle (the caches PPO's policy and update left)")
            print(line)


def _stages(args: argparse.Namespace) -> int:
    """``benchmark stages``: :func:`~washout_gym.train.diagnostics.stage_profile.profile_stages` at
    each of ``--batches`` (default 256), best of ``--repeats`` (at least 40)."""
    from washout_gym.train.diagnostics.stage_profile import format_stages, profile_stages

    rows = [profile_stages(n, repeats=max(40, args.repeats)) for n in args.batches or [256]]
    if args.json:
        print(json.dumps({"stages": rows}, indent=2))
    else:
        print("\n".join(format_stages(r) for r in rows))
    return 0


def _routes(args: argparse.Namespace) -> int:
    """``benchmark routes``: :func:`~washout_gym.train.diagnostics.routes.lanes_filters` and
    :func:`~washout_gym.train.diagnostics.routes.lanes_envelope` (at the first of
    ``--batches``, default 256), :func:`~washout_gym.train.diagnostics.routes.prefetch_probe`
    (at the same size), :func:`~washout_gym.train.diagnostics.routes.sincos_probe` and
    :func:`~washout_gym.train.diagnostics.routes.thread_probes`."""
    from washout_gym.train.diagnostics import routes

    n = (args.batches or [256])[0]
    result = {"lanes_filters": routes.lanes_filters(n, repeats=max(200, args.repeats)),
              "lanes_envelope": routes.lanes_envelope(n, repeats=max(200, args.repeats)),
              "prefetch": routes.prefetch_probe(n, repeats=max(60, args.repeats)),
              "sincos": routes.sincos_probe(repeats=max(5, args.repeats)),
              "thread_probes": routes.thread_probes(repeats=max(3, args.repeats))}
    print(json.dumps(result, indent=2) if args.json else routes.format_routes(result))
    return 0


def run(args: argparse.Namespace) -> int:
    """Measure what ``args.what`` names; print a table or (``--json``) one JSON object."""
    check_arguments(args)
    if args.what == "stages":
        return _stages(args)
    if args.what == "routes":
        return _routes(args)
    batches = args.batches or [1, 16, 256, 4096]
    k, n_scen = args.population
    if k < 0 or n_scen < 0 or (k == 0) != (n_scen == 0) or k * n_scen > MAX_BATCH:
        raise InputError(f"--population takes K S, both >= 1 with K x S <= {MAX_BATCH:,} (or "
                         f"0 0 to skip), got {k} {n_scen}")
    threads = _threads(args.threads)
    result: dict[str, Any] = {}
    if args.what in ("core", "all"):
        result["core"] = [row for th in threads
                          for row in bm.bench_core(batches, args.seconds, th, args.repeats)]
    if args.what in ("env", "all"):
        result["env"] = bm.bench_env(batches, threads, args.seconds, args.ppo_steps,
                                     args.actions, args.ppo_config, args.ppo_envs,
                                     args.repeats, args.busy, (k, n_scen) if k else None)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        _print(result)
    return 0
