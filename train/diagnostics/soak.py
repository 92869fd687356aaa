"""The soak: a long run with random actions over random scenarios, every physics step checked
independently of the limiter's own bookkeeping (``washout-gym soak``, docs/soak.md).

The native vector env (one batched core) is driven with uniformly random actions, held for a
decision interval as usual, over scenarios drawn at random from a split, until at least
``physics_steps`` sim steps (members x sim steps) have run. Every physics step is checked:

- leg lengths are recomputed from the pose by a separate :class:`~washout_gym.envs.physics.hexapod.
  Hexapod` and compared with the stroke [L_min, L_max] (a *stroke violation* is a member-step
  with a leg outside by more than 1e-9 m, or an angle past its Table 2 limit);
- pose, velocity, leg lengths, cab cues and perceived cues must be finite, and so must every
  observation and reward;
- resident memory is sampled at the start (after the first 5 % of the run, when caches are
  warm) and at the end.

Configurations (:data:`CONFIGS`):

- ``exact+guard``: the default limiter (exact limit prediction, stroke guard on). It must show
  zero stroke violations and no non-finite value; its guard activations are reported.
- ``exact-noguard``, ``seed-noguard``: the same with the stroke guard off, with the exact and the
  seed's (Appendix A: longest and shortest leg) limit prediction, to measure how often each
  scheme alone lets a leg leave its stroke.

Episodes never terminate early (``terminate_on: []``) so that every configuration drives the
same amount of motion; they are truncated at the scenario's end and autoreset (NEXT_STEP).
"""

from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from washout_gym.envs.physics.limiter import VIOLATION_TOL
from washout_gym.envs.util.progress import Progress

CONFIGS: dict[str, tuple[str, bool]] = {
    "exact+guard": ("exact", True),
    "exact-noguard": ("exact", False),
    "seed-noguard": ("seed", False),
}
"""Soak configurations -> (sim.limit_method, sim.stroke_guard)."""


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
        """Resident memory growth over the run [MB] (end minus start)."""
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
    """Run one configuration of :data:`CONFIGS` for at least ``physics_steps`` member sim
    steps with ``members`` members, uniformly random actions (``actions="random"``) or the
    reference drive (``"zero"``), over ``scenarios`` (an env config's ``scenarios`` block)."""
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
    next_sample = physics_steps // 5
    bar = Progress(physics_steps, f"soak {config}", "physics steps", enabled=progress)
    try:
        while checker.steps < physics_steps:
            shape = (members, int(np.prod(env.single_action_space.shape or ())))
            a = rng.uniform(-1.0, 1.0, size=shape) if actions == "random" else np.zeros(shape)
            before = checker.steps
            obs, reward, term, trunc, _ = env.step(a.astype(np.float32))
            agent_steps += members
            episodes += int((term | trunc).sum())
            non_finite_rl += int(((~np.isfinite(obs)).any(axis=1) | ~np.isfinite(reward)).sum())
            if not warmed and checker.steps >= warm:
                rss_start = rss_mb()
                warmed = True
            if checker.steps >= next_sample:
                rss_max = max(rss_max, rss_mb())
                next_sample += physics_steps // 5
                bar.set_postfix(violations=checker.independent, guard=checker.guard,
                                rss=f"{rss_max:.0f} MB")
            bar.update(checker.steps - before)
    finally:
        bar.close()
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




def checks(result: SoakResult, max_rss_growth_mb: float = 50.0) -> dict[str, bool]:
    """The pass/fail checks of a soak of the default limiter (``exact+guard``): no stroke
    violation (by the limiter and by the independent check), no non-finite value, resident
    memory flat (growth at most ``max_rss_growth_mb`` [MB]). Named by what they check."""
    growth = result.rss_growth_mb
    return {"zero stroke violations": result.stroke_violations == 0
            and result.stroke_violations_independent == 0,
            "no non-finite value": result.non_finite == 0,
            f"resident memory flat (growth {growth:+.1f} MB <= {max_rss_growth_mb:g} MB)":
            growth <= max_rss_growth_mb}


def to_json(result: SoakResult) -> dict[str, Any]:
    """One result as a JSON-ready dict (with ``rss_growth_mb``)."""
    return {**asdict(result), "rss_growth_mb": round(result.rss_growth_mb, 1)}
