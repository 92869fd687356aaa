"""``washout-gym soak``: a long run with random actions over random scenarios.

The native vector env (one batched core) is driven with uniformly random actions, held for a
decision interval as usual, over scenarios drawn at random from a split, until at least
``--physics-steps`` sim steps (members x sim steps) have run. Every physics step is checked
independently of the limiter's own bookkeeping:

- leg lengths are recomputed from the pose by a separate :class:`~washout_gym.envs.physics.hexapod.
  Hexapod` and compared with the stroke [L_min, L_max] (a *stroke violation* is a member-step
  with a leg outside by more than 1e-9 m, or an angle past its Table 2 limit);
- pose, velocity, leg lengths, cab cues and perceived cues must be finite, and so must every
  observation and reward;
- resident memory is sampled at the start (after the first 5 % of the run, when caches are
  warm) and at the end.

Configurations (``--configs``):

- ``exact+guard``: the default limiter (exact limit prediction, stroke guard on). It must show
  zero stroke violations and no non-finite value; its guard activations are reported.
- ``exact-noguard``, ``seed-noguard``: the same with the stroke guard off, with the exact and the
  seed's (Appendix A: longest and shortest leg) limit prediction, to measure how often each
  scheme alone lets a leg leave its stroke.

Episodes never terminate early (``terminate_on: []``) so that every configuration drives the
same amount of motion; they are truncated at the scenario's end and autoreset (NEXT_STEP).

Exit status: 0 when ``exact+guard`` (if run) has zero violations, no non-finite value and
resident memory growth below ``--max-rss-growth-mb``; 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from washout_gym.envs.physics.limiter import VIOLATION_TOL

CONFIGS: dict[str, tuple[str, bool]] = {
    "exact+guard": ("exact", True),
    "exact-noguard": ("exact", False),
    "seed-noguard": ("seed", False),
}
"""Soak configurations -> (sim.limit_method, sim.stroke_guard)."""


def add_arguments(p: argparse.ArgumentParser) -> None:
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


@dataclass
class SoakResult:
    """What one soak configuration measured. Counts are member-steps at the sim rate."""

    config: str
    limit_method: str
    stroke_guard: bool
    members: int
    physics_steps: int
    agent_steps: int
    episodes: int
    seconds: float
    physics_steps_per_s: float
    stroke_violations: int
    stroke_violations_independent: int
    leg_out_of_stroke: int
    angle_past_limit: int
    worst_leg_excursion_mm: float
    guard_activations: int
    envelope_hits: int
    non_finite: int
    rss_start_mb: float
    rss_end_mb: float
    rss_max_mb: float

    @property
    def rss_growth_mb(self) -> float:
        return self.rss_end_mb - self.rss_start_mb


def rss_mb() -> float:
    """Resident set size of this process [MB] (psutil if installed, else /proc)."""
    try:
        import psutil

        return float(psutil.Process(os.getpid()).memory_info().rss) / 2**20
    except ImportError:  # pragma: no cover - psutil is in the dev extra
        with open("/proc/self/statm", encoding="ascii") as fh:
            pages = int(fh.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


class _Checker:
    """Observes an episode batch (:meth:`~washout_gym.envs.episodes.EpisodeBatch.add_observer`)
    and checks every physics step it makes."""

    def __init__(self, batch: Any) -> None:
        from washout_gym.envs.physics.hexapod import Hexapod

        core = batch.core
        self.core = core
        self.spms = core.sim.spms
        self.hexapod = Hexapod.from_config(self.spms)
        self.lo = self.spms.geometry.leg_min
        self.hi = self.spms.geometry.leg_max
        self.ang = np.asarray(core.base.p_l[3:], dtype=np.float64)
        self.steps = 0
        self.violations = 0
        self.independent = 0
        self.leg_out = 0
        self.angle_out = 0
        self.worst = 0.0
        self.guard = 0
        self.envelope = 0
        self.non_finite = 0
        batch.add_observer(self.on_interval)

    def on_interval(self, sim: Any) -> None:
        """The sim steps of one agent step (:class:`~washout_gym.envs.episodes.SimSteps`)."""
        for j in range(sim.trace.shape[1]):
            self.step(sim.core_step(j))

    def step(self, s: Any) -> Any:
        b = s.base
        self.steps += b.pose.shape[0]
        self.violations += int(b.violation.sum())
        self.guard += int(b.guard.sum())
        self.envelope += int(b.envelope_hit.sum())
        legs = self.hexapod.leg_lengths(b.pose)
        out = np.maximum(self.lo - legs, legs - self.hi).max(axis=1)
        ang_out = (np.abs(b.pose[:, 3:]) - self.ang).max(axis=1)
        self.independent += int(((out > VIOLATION_TOL) | (ang_out > VIOLATION_TOL)).sum())
        self.leg_out += int((out > VIOLATION_TOL).sum())
        self.angle_out += int((ang_out > VIOLATION_TOL).sum())
        self.worst = max(self.worst, float(out.max()))
        finite = (np.isfinite(b.pose).all(axis=1) & np.isfinite(b.velocity).all(axis=1)
                  & np.isfinite(legs).all(axis=1) & np.isfinite(s.f_sim).all(axis=1)
                  & np.isfinite(s.omega_sim).all(axis=1)
                  & np.isfinite(s.perceived_sim).all(axis=1)
                  & np.isfinite(s.perceived_ac).all(axis=1))
        self.non_finite += int((~finite).sum())
        return s


def soak(config: str, physics_steps: int, members: int, seed: int,
         scenarios: dict[str, Any], progress: bool = True, actions: str = "random"
         ) -> SoakResult:
    """Run one configuration for at least ``physics_steps`` member sim steps, with uniformly
    random actions (``actions="random"``) or the reference drive (``"zero"``)."""
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    method, guard = CONFIGS[config]
    env = WashoutTuningVectorEnv(members, sim={"limit_method": method, "stroke_guard": guard},
                                 scenarios=scenarios, terminate_on=[])
    checker = _Checker(env.batch)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    non_finite_rl = int((~np.isfinite(obs)).any(axis=1).sum())
    episodes = agent_steps = 0
    warm = max(physics_steps // 20, 1)
    rss_start = rss_max = rss_mb()
    warmed = False
    t0 = time.perf_counter()
    next_report = physics_steps // 5
    while checker.steps < physics_steps:
        shape = (members, env.single_action_space.shape[0])
        a = rng.uniform(-1.0, 1.0, size=shape) if actions == "random" else np.zeros(shape)
        obs, reward, term, trunc, _ = env.step(a.astype(np.float32))
        agent_steps += members
        episodes += int((term | trunc).sum())
        non_finite_rl += int(((~np.isfinite(obs)).any(axis=1) | ~np.isfinite(reward)).sum())
        if not warmed and checker.steps >= warm:
            rss_start = rss_mb()
            warmed = True
        if checker.steps >= next_report:
            rss_max = max(rss_max, rss_mb())
            next_report += physics_steps // 5
            if progress:
                el = time.perf_counter() - t0
                print(f"  [{config}] {checker.steps:>10,d} physics steps, {el:6.0f} s, "
                      f"violations {checker.independent}, guard {checker.guard}, "
                      f"rss {rss_mb():.0f} MB", file=sys.stderr, flush=True)
    seconds = time.perf_counter() - t0
    rss_end = rss_mb()
    env.close()
    return SoakResult(
        config=config, limit_method=method, stroke_guard=guard, members=members,
        physics_steps=checker.steps, agent_steps=agent_steps, episodes=episodes,
        seconds=round(seconds, 1), physics_steps_per_s=round(checker.steps / seconds),
        stroke_violations=checker.violations,
        stroke_violations_independent=checker.independent,
        leg_out_of_stroke=checker.leg_out, angle_past_limit=checker.angle_out,
        worst_leg_excursion_mm=round(max(checker.worst, 0.0) * 1000.0, 3),
        guard_activations=checker.guard, envelope_hits=checker.envelope,
        non_finite=checker.non_finite + non_finite_rl,
        rss_start_mb=round(rss_start, 1), rss_end_mb=round(rss_end, 1),
        rss_max_mb=round(max(rss_max, rss_end), 1))


def format_table(results: list[SoakResult]) -> str:
    """The results as a fixed-width text table."""
    head = (f"{'config':<14} {'physics steps':>13} {'episodes':>8} {'s':>6} {'steps/s':>8} "
            f"{'violations':>10} {'(indep.)':>8} {'legs':>8} {'angles':>8} {'worst mm':>8} "
            f"{'guard act.':>10} "
            f"{'envelope':>9} {'non-fin.':>8} {'RSS start→end MB':>17}")
    lines = [head, "-" * len(head)]
    for r in results:
        lines.append(
            f"{r.config:<14} {r.physics_steps:>13,d} {r.episodes:>8d} {r.seconds:>6.0f} "
            f"{r.physics_steps_per_s:>8,.0f} {r.stroke_violations:>10,d} "
            f"{r.stroke_violations_independent:>8,d} {r.leg_out_of_stroke:>8,d} "
            f"{r.angle_past_limit:>8,d} {r.worst_leg_excursion_mm:>8.1f} "
            f"{r.guard_activations:>10,d} {r.envelope_hits:>9,d} {r.non_finite:>8d} "
            f"{r.rss_start_mb:>8.0f}→{r.rss_end_mb:<8.0f}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from washout_gym.envs.errors import InputError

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
                    progress=not args.json, actions=args.actions) for c in args.configs]
    print(format_table(results))
    ok = True
    for r in results:
        if r.config != "exact+guard":
            continue
        checks = {"zero stroke violations": r.stroke_violations == 0
                  and r.stroke_violations_independent == 0,
                  "no non-finite value": r.non_finite == 0,
                  f"resident memory flat (growth {r.rss_growth_mb:+.1f} MB <= "
                  f"{args.max_rss_growth_mb:g} MB)": r.rss_growth_mb <= args.max_rss_growth_mb}
        for what, passed in checks.items():
            print(f"{'PASS' if passed else 'FAIL'}: exact+guard: {what}")
            ok &= passed
    data = {"physics_steps": args.physics_steps, "envs": args.envs, "seed": args.seed,
            "actions": args.actions,
            "scenarios": scenarios, "ok": ok,
            "results": [{**asdict(r), "rss_growth_mb": round(r.rss_growth_mb, 1)}
                        for r in results]}
    if args.output:
        from washout_gym.agents.io import atomic_write_json

        atomic_write_json(args.output, data)
    if args.json:
        print(json.dumps(data))
    return 0 if ok else 1
