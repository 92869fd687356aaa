"""Static tuning: CMA-ES over the static action vector (docs/physics.md §9, the strongest non-RL
baseline), as one vector, as a bank of vectors per context, and (see
:mod:`washout_gym.train.tuning.oracle`) per scenario.

A candidate vector ``a`` in [-1, 1]^d is scored in the static env variant (one action per
scenario, held for the whole episode) on a group of scenarios, by one of two objectives:

* ``return`` -- the mean episode return over the group (minus the weighted perceived-error
  cost and limit penalties of the env's reward);
* ``headline`` -- the evaluation's headline metric (:mod:`washout_gym.train.common.headline`): the
  macro-average over the group's scenario families of the mean log-ratio of the candidate's
  perceived-error RMS to the reference drive's (a = 0) on the same scenario; a candidate with
  a stroke violation anywhere is pushed out by :data:`VIOLATION_PENALTY` per scenario share;
  plus ``limit_weight`` times the macro-average of its limit use
  (:class:`~washout_gym.envs.limits.LimitPenalty`, the reward's own limit-hit term; 0 by
  default: the headline alone).

The **static Pareto front** (``front:`` or ``tune --front W ...``, :func:`run_front`) tunes the
vector again for each of a sweep of ``limit_weight`` values, every problem in lockstep and
started from the better of the reference and the vector tuned at the config's own weight
(the front's point at that weight), and writes each point as a static agent file.

Several independent CMA-ES problems (one per group) run in lockstep: each generation, every
problem's whole population is scored in one batch, ``sum over problems of population x group
size`` members of the vector env, grouped into a few envs by episode length
(:class:`StaticScorer`) so that short scenarios do not wait for the longest. One problem over
all training scenarios is ``washout-gym tune``; one problem per context (family, or dominant
channel and frequency band) is the **bank** (``tune --bank family|channel-band``), written as
one JSON file, built from training scenarios only, each vector scored on its context's
validation scenarios for information; one problem per scenario is the oracle.

Config (``configs/tune/*.yaml``), read strictly::

    env: {config: env/spms_static.yaml, overrides: {}}
    objective: return    # return | headline
    bank: none           # none | family | channel-band
    seed: 0              # CMA-ES seed
    budget: 240          # objective evaluations (candidate vectors) per problem
    population: 12       # candidates per generation
    sigma0: 0.3          # initial step size, in action units
    output: runs/tune/spms
    limit_weight: 0.0    # headline objective: + this x macro mean limit use (envs/limits.py)
    front:               # optional: the static Pareto front (run_front, tune --front)
      weights: [1, 3]    # limit_weight of each point (the config's own is the tuned vector)
      budget: 96         # evaluations per point (default: budget)
      sigma0: 0.15       # initial step from the tuned vector (default: sigma0)
"""

from __future__ import annotations

import hashlib
import math
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.io import (
    atomic_save_figure,
    atomic_write_csv,
    atomic_write_json,
    atomic_write_yaml,
)
from washout_gym.agents.static import StaticAgent
from washout_gym.envs.action import action_to_params
from washout_gym.envs.config import PARAM_INDEX, Reader, load_yaml
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.config.paths import recorded_path
from washout_gym.envs.limits import LimitPenalty, agent_substeps, check_limit_weight
from washout_gym.envs.util.errors import ConfigError
from washout_gym.train.common.headline import macro_log_ratio, macro_mean
from washout_gym.train.common.output_folder import check_output_folder, remove_earlier
from washout_gym.train.common.run_config import EnvSpec, read_env_spec

Array = NDArray[np.float64]

OBJECTIVES: tuple[str, ...] = ("return", "headline")
"""What a candidate vector is scored by (module docstring)."""

BANK_CONTEXTS: tuple[str, ...] = ("family", "channel-band")
"""How the bank groups the training scenarios: by family, or by :func:`scenario_context`."""

BANK_ALL = "all"
"""The label of the bank's vector tuned on every training scenario (no context)."""

BANK_FORMAT = "washout-gym/bank"
"""The ``format`` field of a bank file."""

VIOLATION_PENALTY = 10.0
"""Headline objective: added per share of a group's scenarios with a stroke violation (a log
ratio of 10 is a factor e^10: such a candidate never wins)."""

BAND_EDGES_RAD_S: tuple[float, float] = (0.5, 3.0)
"""Frequency bands of :func:`scenario_context`: low < 0.5 <= mid < 3.0 <= high [rad/s]."""


@dataclass(frozen=True)
class FrontConfig:
    """The static Pareto front of a tune config (``front:``): the ``limit_weight`` of each
    point (sorted, distinct), CMA-ES evaluations per point, population and initial step size
    (0: the tune config's)."""

    weights: tuple[float, ...] = ()
    budget: int = 0
    population: int = 0
    sigma0: float = 0.0


@dataclass(frozen=True)
class TuneConfig:
    """A tuning run (see the module docstring for the file format)."""

    env: EnvSpec = field(default_factory=lambda: EnvSpec("pkg:env/spms_static.yaml"))
    objective: str = "return"
    bank: str = "none"
    seed: int = 0
    budget: int = 240
    population: int = 12
    sigma0: float = 0.3
    output: str = "runs/tune/spms"
    switch_in_s: tuple[float, ...] = ()
    """Bank tuning only: the context vectors are scored switched in after each of these
    times [s] from the ``all`` vector (:class:`SwitchInScorer`); empty: from rest."""
    limit_weight: float = 0.0
    """Headline objective: the weight of the macro mean limit use added to the log-ratio
    (:class:`~washout_gym.envs.limits.LimitPenalty`) [log-ratio per unit of limit use]."""
    front: FrontConfig = field(default_factory=FrontConfig)
    source: str = "<defaults>"
    given: str = ""
    """The config file as the caller named it (``--config``; "" for a mapping): what the
    run's files record when it lies outside the working directory
    (:func:`~washout_gym.envs.config.paths.recorded_path`)."""

    def penalty(self, weight: float | None = None) -> LimitPenalty:
        """The limit-use penalty of the tuned env's reward at ``weight`` (default
        ``limit_weight``)."""
        return LimitPenalty.of(self.env.build().reward,
                               self.limit_weight if weight is None else weight)

    def to_dict(self) -> dict[str, Any]:
        """The config as a JSON-able mapping (its env spec as :meth:`EnvSpec.to_dict`), without
        ``source`` and ``given``."""
        d = asdict(self)
        d["env"] = self.env.to_dict()
        d.pop("source")
        d.pop("given")
        d["front"] = {**d["front"], "weights": list(self.front.weights)}
        return d


def _switch_times(r: Reader) -> tuple[float, ...]:
    """``switch_in_s``: a list of 1 to 8 times in [0, 3600] s (absent: empty)."""
    v = r.raw("switch_in_s", default=[])
    if not isinstance(v, (list, tuple)) or len(v) > 8:
        raise r.error("switch_in_s", v, "a list of at most 8 times [s]")
    return tuple(r.check_float(f"switch_in_s[{i}]", x, 0.0, 3600.0) for i, x in enumerate(v))


def _read_front(r: Reader, weights: Sequence[float] | None) -> FrontConfig:
    """The optional ``front:`` mapping; ``weights`` (``--front``) replace its weights."""
    f = r.sub("front") if r.has("front") else Reader({}, r.source, "front.", r.base)
    raw = f.raw("weights", default=[])
    if weights is not None:
        raw = list(weights)
    if not isinstance(raw, (list, tuple)) or len(raw) > 32:
        raise f.error("weights", raw, "a list of at most 32 limit weights (numbers >= 0)")
    ws = sorted({check_limit_weight(w, f"{r.source}: front.weights[{i}]")
                 for i, w in enumerate(raw)})
    front = FrontConfig(tuple(ws), f.int("budget", 0, 10**7, default=0),
                        f.int("population", 0, 10**4, default=0),
                        f.float("sigma0", 0.0, 2.0, default=0.0))
    f.finish()
    return front


def read_tune_config(path: str | Path | dict[str, Any], front: Sequence[float] | None = None,
                     **overrides: Any) -> TuneConfig:
    """Read a tune config file (or mapping); ``overrides`` replace top-level keys (None
    values are ignored); ``front`` (``tune --front``) replaces ``front.weights``."""
    if isinstance(path, dict):
        data, src, given = dict(path), "<tune config mapping>", ""
    else:
        data, src = load_yaml(path)
        given = os.fspath(path)
    data.update({k: v for k, v in overrides.items() if v is not None})
    r = Reader(data, src)
    env = read_env_spec(r.sub("env"), "pkg:env/spms_static.yaml")
    cfg = TuneConfig(
        env=env,
        objective=r.choice("objective", list(OBJECTIVES), default="return"),
        bank=r.choice("bank", ["none", *BANK_CONTEXTS], default="none"),
        seed=r.int("seed", 0, 2**31 - 1, default=0),
        budget=r.int("budget", 2, 10**7),
        population=r.int("population", 2, 10**4, default=12),
        sigma0=r.float("sigma0", 0.0, 2.0, lo_open=True, default=0.3),
        output=r.str("output"),
        switch_in_s=_switch_times(r),
        limit_weight=check_limit_weight(r.raw("limit_weight", default=0.0),
                                        f"{src}: key 'limit_weight'"),
        front=_read_front(r, front),
        source=src,
        given=given,
    )
    r.finish()
    if cfg.limit_weight > 0 and cfg.objective != "headline":
        raise r.error("limit_weight", cfg.limit_weight,
                      "0 with objective 'return' (the return already holds the reward's "
                      "limit terms: set the env's reward.limit_weight instead)")
    if not cfg.env.build().static:
        raise r.error("env.config", cfg.env.config,
                      "a static env variant (static: true, e.g. env/spms_static.yaml)")
    return cfg


# ---------------------------------------------------------------------------------------------
# Scoring (scenario, vector) pairs in the static env
# ---------------------------------------------------------------------------------------------

STAT_KEYS: tuple[str, ...] = ("reward", "perceived_error_rms", "guard_activations",
                              "envelope_hits", "stroke_violations", "steps")
"""Per-pair results of :meth:`StaticScorer.__call__` (the reward is the episode return,
``steps`` its sim steps)."""

_STEP_COST_MEMBERS = 32.0
"""The fixed cost of one batched sim step in members' worth (measured: ~33 µs per step plus
~1.1 µs per member at batch 100-400), for choosing the length buckets."""


def episode_sim_steps(cfg: EnvConfig, names: Sequence[str]) -> NDArray[np.intp]:
    """Sim steps of each scenario's (static) episode in ``cfg``: the whole scenario in whole
    decision intervals, capped at ``max_episode_steps`` intervals."""
    from washout_gym.envs.episodes import ScenarioBank

    bank = ScenarioBank(cfg.scenario_config, cfg.sim.dt)
    bank.ensure(list(dict.fromkeys(names)))
    n = np.array([bank.lengths[bank.index[s]] for s in names], dtype=np.intp)
    n = n // cfg.substeps * cfg.substeps
    if cfg.max_episode_steps:
        n = np.minimum(n, cfg.max_episode_steps * cfg.substeps)
    return n


def length_buckets(lengths: NDArray[np.intp], fixed: float = _STEP_COST_MEMBERS
                   ) -> list[NDArray[np.intp]]:
    """Indices of ``lengths`` split into groups that minimise the batched cost
    sum_b max(length in b) x (fixed + members of b), over contiguous runs of the sorted
    lengths (dynamic programming)."""
    order = np.argsort(lengths, kind="stable")
    vals, counts = np.unique(lengths[order], return_counts=True)
    k = len(vals)
    cum = np.concatenate([[0], np.cumsum(counts)])
    best = np.full(k + 1, np.inf)
    best[0] = 0.0
    cut = np.zeros(k + 1, dtype=np.intp)
    for j in range(1, k + 1):
        for i in range(j):
            c = best[i] + float(vals[j - 1]) * (fixed + float(cum[j] - cum[i]))
            if c < best[j]:
                best[j], cut[j] = c, i
    out = []
    j = k
    while j > 0:
        i = int(cut[j])
        out.append(order[cum[i]:cum[j]])
        j = i
    return out[::-1]


def _pair_actions(actions: Array, n: int, d: int) -> Array:
    """A scorer's ``(n, d)`` actions as float64, or a ValueError naming the shape needed."""
    a = np.asarray(actions, dtype=np.float64)
    if a.shape != (n, d):
        raise ValueError(f"need actions of shape {(n, d)}, got {a.shape}")
    return a


class StaticScorer:
    """Scores a fixed list of scenarios, each with its own action vector per call, in the
    static env ``cfg`` (one vector env per length bucket, each sized to its bucket).

    Args:
        cfg: a static env config (its scenarios pool is ignored; ``names`` are flown).
        names: the scenario of every pair (repeats allowed: one per candidate).
    """

    def __init__(self, cfg: EnvConfig, names: Sequence[str]) -> None:
        from washout_gym.envs.vector_env import WashoutTuningVectorEnv

        if not cfg.static:
            raise ConfigError(f"env {cfg.name!r}: scoring static vectors needs a static env "
                              f"variant (static: true)")
        self.cfg = cfg
        self.names = list(names)
        self.d = len(cfg.action)
        pool = list(dict.fromkeys(self.names))
        run_cfg = load_scenarios(cfg, pool)
        self.agent_substeps = 0  # one agent step per (static) episode
        self.steps = episode_sim_steps(cfg, self.names).astype(np.float64)
        self.buckets = length_buckets(self.steps.astype(np.intp))
        self.envs = [WashoutTuningVectorEnv(len(b), run_cfg) for b in self.buckets]

    def __len__(self) -> int:
        return len(self.names)

    def __call__(self, actions: Array) -> dict[str, Array]:
        """``(len(names), d)`` actions -> per-pair :data:`STAT_KEYS` arrays."""
        a = _pair_actions(actions, len(self.names), self.d)
        out = {k: np.zeros(len(self.names)) for k in STAT_KEYS}
        for idx, env in zip(self.buckets, self.envs):
            env.reset(seed=0, options={"scenario": [self.names[i] for i in idx]})
            _, reward, _, _, info = env.step(a[idx])
            out["reward"][idx] = reward
            for k in STAT_KEYS[1:-1]:
                out[k][idx] = np.asarray(info[k], dtype=np.float64)
        out["steps"] = self.steps.copy()
        return out


class SwitchInScorer:
    """Scores vectors as :class:`StaticScorer` does, but each one *switched in* during the
    flight: the drive flies ``prefix`` (a normalised vector, e.g. the bank's ``all``) for the
    first ``after_s`` seconds, then the candidate until the end, in the dynamic twin of the
    static env ``cfg`` (same physics, horizon cap and action set). Every scenario is flown once
    per entry of ``after_s``, and its stats are the mean over them.

    This is how an online context agent uses a vector (it can know the context only after
    some of the flight), and the cab's state at the switch (position, velocity, tilt) is what
    the new vector has to wash out: a vector tuned from rest can drive it into the stroke guard
    (docs/physics.md §9.2)."""

    def __init__(self, cfg: EnvConfig, names: Sequence[str], prefix: Array,
                 after_s: Sequence[float]) -> None:
        from dataclasses import replace

        from washout_gym.envs.vector_env import WashoutTuningVectorEnv

        self.cfg = cfg
        self.names = list(names)
        self.d = len(cfg.action)
        self.prefix = np.asarray(prefix, dtype=np.float64).reshape(self.d)
        self.after = [max(int(round(a / cfg.decision_interval)), 0) for a in after_s]
        if not self.after:
            raise ConfigError("switch-in scoring needs at least one switch time")
        run_cfg = replace(load_scenarios(cfg, list(dict.fromkeys(self.names))), static=False)
        self.n = len(self.names) * len(self.after)
        self.agent_substeps = run_cfg.substeps
        self.env = WashoutTuningVectorEnv(self.n, run_cfg)
        self.switch = np.repeat(np.array(self.after), len(self.names))

    def __len__(self) -> int:
        return len(self.names)

    def __call__(self, actions: Array) -> dict[str, Array]:
        """``(len(names), d)`` actions -> per-pair :data:`STAT_KEYS` arrays."""
        a = _pair_actions(actions, len(self.names), self.d)
        cand = np.tile(a, (len(self.after), 1))
        prefix = np.broadcast_to(self.prefix, cand.shape)
        env = self.env
        env.reset(seed=0, options={"scenario": self.names * len(self.after)})
        out = {k: np.zeros(self.n) for k in STAT_KEYS}
        done = np.zeros(self.n, dtype=bool)
        t = 0
        while not done.all():
            act = np.where((t < self.switch)[:, None], prefix, cand)
            _, reward, term, trunc, _ = env.step(act)
            out["reward"] += np.where(done, 0.0, reward)
            for i in np.flatnonzero((term | trunc) & ~done):
                m = env.batch.episode_metrics(int(i))
                for k in STAT_KEYS[1:]:
                    out[k][i] = float(m[k])
            done |= term | trunc
            t += 1
        return {k: v.reshape(len(self.after), len(self.names)).mean(axis=0)
                for k, v in out.items()}


def load_scenarios(cfg: EnvConfig, names: Sequence[str]) -> EnvConfig:
    """``cfg`` with its scenario pool set to ``names`` (same physics and action set)."""
    from dataclasses import replace

    return replace(cfg, scenario_names=tuple(names))


# ---------------------------------------------------------------------------------------------
# Lockstep CMA-ES
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Problem:
    """One CMA-ES problem: a vector for the scenarios ``names`` (families alongside)."""

    label: str
    names: tuple[str, ...]
    families: tuple[str, ...]


@dataclass
class ProblemResult:
    """Best vector of one problem: ``action`` (normalised), its objective ``score`` (lower is
    better), the reference's score, per-scenario stats of the best and of the reference, the
    evaluations spent and whether CMA-ES stopped on its own."""

    problem: Problem
    action: Array
    score: float
    reference_score: float
    stats: dict[str, Array]
    reference_stats: dict[str, Array]
    evaluations: int
    converged: bool


def objective_values(objective: str, stats: dict[str, Array], ref_error: Array,
                     families: Sequence[str], penalty: LimitPenalty | None = None,
                     substeps: int = 0) -> Array:
    """Objective (lower is better) of each candidate row: ``stats`` arrays ``(P, S)`` over
    the problem's scenarios, ``ref_error`` ``(S,)`` the reference's perceived-error RMS.
    ``penalty`` (headline objective): its cost of the candidate's limit use, flown at
    ``substeps`` sim steps per agent step (0: the static variant), macro-averaged over the
    families as the log-ratio is, is added (none when None or of weight 0)."""
    if objective == "return":
        return -stats["reward"].mean(axis=1)
    h = macro_log_ratio(stats["perceived_error_rms"], ref_error, families)
    h = h + VIOLATION_PENALTY * (stats["stroke_violations"] > 0).mean(axis=1)
    if penalty is not None and penalty.weight > 0:
        h = h + penalty.weight * macro_mean(penalty.use_of(stats, substeps), families)
    return np.asarray(h)


def tune_lockstep(cfg: EnvConfig, problems: Sequence[Problem], objective: str, budget: int,
                  population: int, sigma0: float, seed: int, progress: bool = True,
                  desc: str = "CMA-ES", starts: Sequence[Array] = (),
                  scorer_of: Any = None,
                  penalties: Sequence[LimitPenalty | None] | LimitPenalty | None = None,
                  ) -> tuple[list[ProblemResult], list[dict[str, Any]], bool]:
    """Run one CMA-ES per problem in lockstep (module docstring). Returns the results, the
    history (one row per generation and problem) and whether it was interrupted (Ctrl-C: the
    best vectors so far are returned).

    Every problem first scores the reference (a = 0) and each vector of ``starts``; its
    CMA-ES starts from the best of them (so the result is never worse than any), with
    ``sigma0``. These count against ``budget``. ``scorer_of(cfg, names)`` makes the scorer
    (default :class:`StaticScorer`; :class:`SwitchInScorer` for a bank's context vectors).
    ``penalties``: the headline objective's limit-use penalty, one for all problems or one
    per problem (:func:`objective_values`; None: none)."""
    import cma

    from washout_gym.envs.util.progress import Progress

    if objective not in OBJECTIVES:
        raise ConfigError(f"unknown objective {objective!r}; allowed: {list(OBJECTIVES)}")
    d = len(cfg.action)
    make = scorer_of or StaticScorer
    pen: list[LimitPenalty | None] = (list(penalties) if isinstance(penalties, (list, tuple))
                                      else [penalties] * len(problems))  # type: ignore[list-item]
    if len(pen) != len(problems):
        raise ValueError(f"{len(pen)} penalties for {len(problems)} problems")
    ref_scorer = make(cfg, list(dict.fromkeys(n for p in problems for n in p.names)))
    # sim steps per agent step of the scored episodes (a SwitchInScorer flies the dynamic twin)
    sub = int(getattr(ref_scorer, "agent_substeps", agent_substeps(cfg)))

    def score(g: int, st: dict[str, Array]) -> Array:
        return objective_values(objective, st, ref_err[g], problems[g].families, pen[g], sub)

    t0 = time.perf_counter()
    unique = list(dict.fromkeys(n for p in problems for n in p.names))
    ref_stats_all = ref_scorer(np.zeros((len(unique), d)))
    pos = {n: i for i, n in enumerate(unique)}
    ref_stats = [{k: v[[pos[n] for n in p.names]] for k, v in ref_stats_all.items()}
                 for p in problems]
    ref_err = [s["perceived_error_rms"] for s in ref_stats]
    ref_score = [float(score(g, {k: v[None] for k, v in s.items()})[0])
                 for g, s in enumerate(ref_stats)]
    best = [np.zeros(d) for _ in problems]
    best_score = list(ref_score)
    best_stats = [dict(s) for s in ref_stats]
    for x in starts:
        x = np.clip(np.asarray(x, dtype=np.float64).reshape(d), -1.0, 1.0)
        st_all = make(cfg, unique)(np.repeat(x[None], len(unique), axis=0))
        for g, p in enumerate(problems):
            st = {k: v[[pos[n] for n in p.names]] for k, v in st_all.items()}
            sc = float(score(g, {k: v[None] for k, v in st.items()})[0])
            if sc < best_score[g]:
                best[g], best_score[g], best_stats[g] = x.copy(), sc, st
    layout = [(g, c, n) for g, p in enumerate(problems) for c in range(population)
              for n in p.names]
    scorer = make(cfg, [n for _, _, n in layout])
    start = np.cumsum([0] + [population * len(p.names) for p in problems])
    strategies = [cma.CMAEvolutionStrategy(best[g].copy(), sigma0, {
        "bounds": [-1.0, 1.0], "popsize": population, "seed": seed + 1 + g, "verbose": -9,
        "maxfevals": budget - len(starts)}) for g in range(len(problems))]
    evals = [1 + len(starts)] * len(problems)
    history: list[dict[str, Any]] = []
    interrupted = False
    generations = int(math.ceil(max(budget - 1 - len(starts), 0) / population))
    bar = Progress(generations, desc, "generations", enabled=progress)
    try:
        for gen in range(1, generations + 1):
            live = [g for g, es in enumerate(strategies) if not es.stop()]
            if not live:
                break
            asked: dict[int, list[Any]] = {g: strategies[g].ask() for g in live}
            actions = np.zeros((len(layout), d))
            for g, p in enumerate(problems):
                cand = (np.clip(np.array(asked[g]), -1.0, 1.0) if g in asked
                        else np.repeat(best[g][None], population, axis=0))
                block = np.repeat(cand, len(p.names), axis=0)
                actions[start[g]:start[g + 1]] = block
            stats = scorer(actions)
            for g in live:
                p = problems[g]
                sl = slice(start[g], start[g + 1])
                st = {k: v[sl].reshape(population, len(p.names)) for k, v in stats.items()}
                scores = score(g, st)
                strategies[g].tell(asked[g], list(scores))
                evals[g] += population
                j = int(np.argmin(scores))
                if scores[j] < best_score[g]:
                    best_score[g] = float(scores[j])
                    best[g] = np.clip(np.array(asked[g][j]), -1.0, 1.0)
                    best_stats[g] = {k: v[j].copy() for k, v in st.items()}
                history.append({
                    "problem": p.label, "generation": gen, "evaluations": evals[g],
                    "best_score": best_score[g], "generation_best": float(scores[j]),
                    "generation_mean": float(scores.mean()),
                    "reference_score": ref_score[g], "sigma": float(strategies[g].sigma),
                    "seconds": time.perf_counter() - t0})
            bar.update(1)
            if len(problems) == 1:
                bar.set_postfix(best=f"{best_score[0]:.4g}", ref=f"{ref_score[0]:.4g}")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    results = [ProblemResult(p, best[g], best_score[g], ref_score[g], best_stats[g],
                             ref_stats[g], evals[g], bool(strategies[g].stop()))
               for g, p in enumerate(problems)]
    return results, history, interrupted


# ---------------------------------------------------------------------------------------------
# One vector on all training scenarios (washout-gym tune)
# ---------------------------------------------------------------------------------------------


@dataclass
class TuneResult:
    """best: the best vector found (normalised actions); best_score: its mean training
    return (objective ``return``) or minus its headline log-ratio (``headline``), so that
    higher is better for both; reference_score: the reference drive's (a = 0); history: one
    row per generation."""

    best: np.ndarray
    best_score: float
    reference_score: float
    history: list[dict[str, Any]]
    interrupted: bool
    agent_path: Path
    seconds: float


def _families(cfg: EnvConfig, names: Sequence[str]) -> tuple[str, ...]:
    from washout_gym.envs.scenarios import ScenarioLibrary

    lib = ScenarioLibrary.from_config(cfg.scenario_config)
    return tuple(lib.entry(n).family for n in names)


def _prepare(cfg: TuneConfig, overwrite: bool
             ) -> tuple[EnvConfig, list[str], tuple[str, ...], list[str]]:
    """The env config, the scenarios and their families of a tuning run, built (each scenario
    named, built or read) before anything is written, and the earlier tuning's files its
    output folder holds (refused without ``overwrite``:
    :func:`~washout_gym.train.common.output_folder.check_output_folder`)."""
    from washout_gym.envs.episodes import scenario_pool

    env_cfg = cfg.env.build()
    names = list(scenario_pool(env_cfg))
    families = _families(env_cfg, names)  # an unknown scenario fails here
    episode_sim_steps(env_cfg, names)     # one that cannot be built or read here
    earlier = check_output_folder(cfg.output, "tune", overwrite=overwrite,
                                  config=cfg.source)
    return env_cfg, names, families, earlier


def _open_output(cfg: TuneConfig, earlier: list[str], writes: tuple[str, ...]) -> Path:
    """The output folder, once the run is validated: the earlier tuning's files it does not
    write (``writes``) removed, the resolved ``config.yaml`` written."""
    out = Path(cfg.output)
    out.mkdir(parents=True, exist_ok=True)
    remove_earlier(out, earlier, keep=writes)
    atomic_write_yaml(out / "config.yaml", cfg.to_dict(), header=f"# resolved tune config "
                      f"(from {recorded_path(cfg.given, cfg.source)})\n")
    return out


def run_tuning(cfg: TuneConfig, progress: bool = True, overwrite: bool = False) -> TuneResult:
    """Run CMA-ES and write ``best.json``, ``washout.yaml``, ``history.csv``,
    ``convergence.png`` and the resolved ``config.yaml`` into ``cfg.output`` (atomically,
    also when interrupted). With ``cfg.bank`` set, tunes a bank instead (:func:`run_bank`)
    and returns the result of its first vector (its file is ``bank.json``). An output folder
    that holds an earlier tuning is replaced only with ``overwrite``; one that holds
    another command's output is refused (:mod:`washout_gym.train.common.output_folder`)."""
    if cfg.bank != "none":
        return run_bank(cfg, progress=progress, overwrite=overwrite)
    env_cfg, names, families, earlier = _prepare(cfg, overwrite)
    out = _open_output(cfg, earlier, ("best.json", "washout.yaml", "convergence.png"))
    t0 = time.perf_counter()
    problem = Problem("all", tuple(names), families)
    (res,), history, interrupted = tune_lockstep(env_cfg, [problem], cfg.objective,
                                                 cfg.budget, cfg.population, cfg.sigma0,
                                                 cfg.seed, progress, penalties=cfg.penalty())
    sign = -1.0  # scores are minimised; the result reports "higher is better"
    params = action_to_params(env_cfg, res.action[None])[0]
    agent = StaticAgent(
        res.action, tuple(p.name for p in env_cfg.action), name="tuned",
        params={p.name: float(params[PARAM_INDEX[p.name]]) for p in env_cfg.action},
        train_score=sign * res.score, env_spec=cfg.env.to_dict(),
        extra={"reference_score": sign * res.reference_score, "objective": cfg.objective,
               "limit_weight": cfg.limit_weight,
               "limit_penalty": cfg.penalty().to_dict(),
               "training_scenarios": list(names),
               "tuner": {"method": "CMA-ES (cma)", "seed": cfg.seed, "budget": cfg.budget,
                         "population": cfg.population, "sigma0": cfg.sigma0,
                         "evaluations": res.evaluations, "interrupted": interrupted}})
    agent_path = agent.save(out / "best.json")
    write_washout_yaml(env_cfg, params, out / "washout.yaml",
                       f"CMA-ES static tuning ({recorded_path(cfg.given, cfg.source)}), "
                       f"training score {sign * res.score:.6g}")
    atomic_write_csv(out / "history.csv", history)
    plot_convergence(history, out / "convergence.png", cfg.objective)
    return TuneResult(res.action, sign * res.score, sign * res.reference_score, history,
                      interrupted, agent_path, time.perf_counter() - t0)


# ---------------------------------------------------------------------------------------------
# The static Pareto front over the limit-use penalty weight (washout-gym tune --front)
# ---------------------------------------------------------------------------------------------

FRONT_FORMAT = "washout-gym/front"
"""The ``format`` field of a front's ``front.json``."""

FRONT_PREFIX = "front_w"
"""Agent names of the front's points: ``front_w<limit weight>`` (the evaluation's report
draws the front through the static agents so named and the ``tuned`` anchor)."""


def front_name(weight: float) -> str:
    """The agent name of the front's point at ``weight`` (``front_w3``, ``front_w0.5``)."""
    return f"{FRONT_PREFIX}{weight:g}"


@dataclass
class FrontResult:
    """The front's points (one mapping per weight, ascending: ``weight``, ``agent`` (file
    name in ``folder``), ``name``, the training ``headline`` (exp(H) - 1, unpenalised),
    ``headline_log``, ``limit_use`` (macro mean L), ``envelope_hits_per_min``,
    ``guarded_steps_per_min``, ``objective``, ``evaluations``, ``source``), the folder they
    were written to, and whether the tuning was interrupted."""

    points: list[dict[str, Any]]
    folder: Path
    interrupted: bool
    seconds: float


def _start_agent(cfg: TuneConfig, start: str | Path, env_cfg: EnvConfig) -> StaticAgent:
    """The vector tuned at the config's own weight (a ``best.json``), checked to be one."""
    agent = StaticAgent.load(start)
    names = tuple(p.name for p in env_cfg.action)
    if tuple(agent.action_names or ()) != names:
        raise ConfigError(f"front start {str(start)!r}: a vector for "
                          f"{list(agent.action_names or ())}, the config tunes {list(names)}")
    own = float(agent.extra.get("limit_weight", 0.0))
    if agent.extra.get("objective") != cfg.objective or own != cfg.limit_weight:
        raise ConfigError(f"front start {str(start)!r}: tuned with objective "
                          f"{agent.extra.get('objective')!r} at limit_weight {own:g}; the "
                          f"front's point at this config's weight must be tuned with "
                          f"objective {cfg.objective!r} at limit_weight {cfg.limit_weight:g}")
    mine = cfg.env.to_dict()
    theirs = agent.env_spec or {}
    if theirs.get("overrides", {}) != mine.get("overrides", {}) or \
            Path(str(theirs.get("config", ""))).name != Path(str(mine["config"])).name:
        raise ConfigError(f"front start {str(start)!r}: tuned in env {theirs.get('config')!r} "
                          f"{theirs.get('overrides', {})}, the config tunes "
                          f"{mine['config']!r} {mine.get('overrides', {})}")
    return agent


def limit_rates(stats: dict[str, Array], dt: float) -> tuple[Array, Array]:
    """Per scenario: envelope-hit and guarded sim steps per minute of flight [1/min]
    (``dt`` the sim step [s])."""
    minutes = np.maximum(np.asarray(stats["steps"], dtype=np.float64), 1.0) * dt / 60.0
    return (np.asarray(stats["envelope_hits"]) / minutes,
            np.asarray(stats["guard_activations"]) / minutes)


def run_front(cfg: TuneConfig, start: str | Path | None = None, progress: bool = True,
              overwrite: bool = False) -> FrontResult:
    """The static Pareto front (module docstring) into ``<cfg.output>/front/``: the vector at
    the config's own ``limit_weight`` is ``start`` (a ``best.json`` of this config), or tuned
    now (:func:`run_tuning`); one CMA-ES problem per other weight of ``cfg.front``, all in
    lockstep on the TRAINING scenarios, each started from the better (under its own
    penalised objective) of the reference and that vector, ``front.budget`` evaluations each.
    Writes ``w<weight>.json`` (a static agent per point, with its weight, penalty and
    provenance), ``front.json``, ``front.csv`` and ``history.csv``. A ``front/`` that holds an
    earlier front is replaced only with ``overwrite`` (which, with no ``start``, also lets the
    tuning replace the earlier one in ``cfg.output``); an output folder holding another
    command's output is refused (:mod:`washout_gym.train.common.output_folder`)."""
    from washout_gym.envs.scenarios import ScenarioLibrary
    from washout_gym.envs.util.io import atomic_write_bytes

    if not cfg.front.weights:
        raise ConfigError(f"{cfg.source}: no front weights (front.weights or tune --front W ...)")
    if cfg.objective != "headline" or cfg.bank != "none":
        raise ConfigError(f"{cfg.source}: the front tunes one vector on the headline objective "
                          f"(objective: headline, bank: none), got objective "
                          f"{cfg.objective!r}, bank {cfg.bank!r}")
    t0 = time.perf_counter()
    out = Path(cfg.output) / "front"

    def check_folders() -> None:
        check_output_folder(cfg.output, "tune", overwrite=True,  # the front adds to a tuning
                            config=cfg.source)
        check_output_folder(out, "front", overwrite=overwrite)

    if start is None:
        check_folders()  # before the tuning runs (which checks cfg.output itself)
        start = run_tuning(cfg, progress=progress, overwrite=overwrite).agent_path
    env_cfg = cfg.env.build()
    names = list(scenario_pool_of(env_cfg))
    lib = ScenarioLibrary.from_config(env_cfg.scenario_config)
    foreign = [n for n in names if lib.split_of(n) != "train"]
    if foreign:
        raise ConfigError(f"front: scenario(s) {foreign[:5]} of the pool are not training "
                          f"scenarios; the front is tuned on the training split only")
    base = _start_agent(cfg, start, env_cfg)
    check_folders()
    out.mkdir(parents=True, exist_ok=True)  # validated: only now is the folder written
    fam = _families(env_cfg, names)
    others = [w for w in cfg.front.weights if w != cfg.limit_weight]
    budget = cfg.front.budget or cfg.budget
    population = cfg.front.population or cfg.population
    sigma0 = cfg.front.sigma0 or cfg.sigma0
    problems = [Problem(front_name(w), tuple(names), fam) for w in others]
    results: list[ProblemResult] = []
    history: list[dict[str, Any]] = []
    interrupted = False
    if problems:
        results, history, interrupted = tune_lockstep(
            env_cfg, problems, "headline", budget, population, sigma0, cfg.seed, progress,
            desc=f"CMA-ES front ({len(problems)} weights)", starts=[base.action],
            penalties=[cfg.penalty(w) for w in others])
    scorer = StaticScorer(env_cfg, names + names)
    d = len(env_cfg.action)
    both = scorer(np.concatenate([np.repeat(base.action[None], len(names), axis=0),
                                  np.zeros((len(names), d))]))
    own = {k: v[:len(names)] for k, v in both.items()}
    ref = {k: v[len(names):] for k, v in both.items()}
    start_bytes = Path(start).read_bytes()
    atomic_write_bytes(out / f"w{cfg.limit_weight:g}.json", start_bytes)
    points = [_front_point(cfg, env_cfg, cfg.limit_weight, base.action, own, ref, fam,
                           f"w{cfg.limit_weight:g}.json", base.extra.get("tuner", {}).get(
                               "evaluations", 0), f"the tuned vector ({Path(start).name})")]
    sha = hashlib.sha256(start_bytes).hexdigest()
    for w, r in zip(others, results):
        file = f"w{w:g}.json"
        params = action_to_params(env_cfg, r.action[None])[0]
        point = _front_point(cfg, env_cfg, w, r.action, r.stats, ref, fam, file,
                             r.evaluations, "tuned now")
        StaticAgent(
            r.action, tuple(p.name for p in env_cfg.action), name=front_name(w),
            params={p.name: float(params[PARAM_INDEX[p.name]]) for p in env_cfg.action},
            train_score=-r.score, env_spec=cfg.env.to_dict(),
            extra={"reference_score": -r.reference_score, "objective": "headline",
                   "limit_weight": w, "limit_penalty": cfg.penalty(w).to_dict(),
                   "front": {k: point[k] for k in ("headline", "limit_use",
                                                   "envelope_hits_per_min",
                                                   "guarded_steps_per_min")},
                   "training_scenarios": list(names),
                   "tuner": {"method": "CMA-ES (cma), the static Pareto front's point",
                             "seed": cfg.seed, "budget": budget, "population": population,
                             "sigma0": sigma0, "evaluations": r.evaluations,
                             "cma_stop": r.converged, "interrupted": interrupted,
                             "start": {"file": Path(start).name, "sha256": sha,
                                       "limit_weight": cfg.limit_weight}}}).save(out / file)
        points.append(point)
    points.sort(key=lambda p: p["weight"])
    seconds = time.perf_counter() - t0
    atomic_write_json(out / "front.json", {
        # the output folder is where front.json lies: written relative to it, as every path
        # washout-gym writes (no machine path in a file that may be moved or committed)
        "format": FRONT_FORMAT, "kind": "front", "config": {**cfg.to_dict(), "output": "."},
        "limit_penalty": cfg.penalty(1.0).to_dict(), "split": "train",
        "scenarios": len(names), "families": len(set(fam)), "points": points,
        "seconds": round(seconds, 1), "interrupted": interrupted})
    atomic_write_csv(out / "front.csv", points)
    if history:
        atomic_write_csv(out / "history.csv", history)
    return FrontResult(points, out, interrupted, seconds)


def scenario_pool_of(env_cfg: EnvConfig) -> list[str]:
    """The scenarios a tune config's env flies (its pool)."""
    from washout_gym.envs.episodes import scenario_pool

    return list(scenario_pool(env_cfg))


def _front_point(cfg: TuneConfig, env_cfg: EnvConfig, weight: float, action: Array,
                 stats: dict[str, Array], ref: dict[str, Array], fam: Sequence[str],
                 file: str, evaluations: int, source: str) -> dict[str, Any]:
    """One row of the front's table, on the training scenarios."""
    h = float(macro_log_ratio(stats["perceived_error_rms"][None], ref["perceived_error_rms"],
                              fam)[0])
    use = cfg.penalty(weight).use_of(stats, agent_substeps(env_cfg))
    env_min, guard_min = limit_rates(stats, env_cfg.sim.dt)
    return {"weight": weight, "name": "tuned" if weight == cfg.limit_weight
            else front_name(weight), "agent": file, "headline": math.expm1(h),
            "headline_log": h, "limit_use": float(macro_mean(use, fam)),
            "envelope_hits_per_min": float(macro_mean(env_min, fam)),
            "guarded_steps_per_min": float(macro_mean(guard_min, fam)),
            "objective": float(objective_values("headline", {k: v[None] for k, v in
                                                             stats.items()},
                                                ref["perceived_error_rms"], fam,
                                                cfg.penalty(weight),
                                                agent_substeps(env_cfg))[0]),
            "evaluations": int(evaluations), "source": source,
            "action": [float(x) for x in action]}


# ---------------------------------------------------------------------------------------------
# Bank of vectors per context
# ---------------------------------------------------------------------------------------------


def scenario_context(scenario: Any, thresholds: Sequence[float],
                     edges: tuple[float, float] = BAND_EDGES_RAD_S) -> str:
    """The channel-band context of a scenario, ``'<channel>:<band>'`` (e.g. ``'roll:mid'``):
    the channel (fx, fy, fz, p, q, r) whose deviation from the first sample, divided by its
    perception threshold, has the largest RMS, and the band (low/mid/high, :data:`edges`) of
    that deviation's spectral centroid (the power-weighted mean of log frequency over
    0.05-30 rad/s, Hann window)."""
    from washout_gym.envs.physics.metrics import CHANNELS

    sig = np.concatenate([scenario.specific_force, scenario.angular_rate], axis=1)
    dev = (sig - sig[0]) / np.asarray(thresholds, dtype=np.float64)
    c = int(np.argmax(np.sqrt((dev**2).mean(axis=0))))
    x = dev[:, c] - dev[:, c].mean()
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size))) ** 2
    om = 2.0 * np.pi * np.fft.rfftfreq(x.size, scenario.dt)
    sel = (om >= 0.05) & (om <= 30.0)
    if spec[sel].sum() <= 0.0:
        band = "low"
    else:
        centroid = math.exp(float((spec[sel] * np.log(om[sel])).sum() / spec[sel].sum()))
        band = "low" if centroid < edges[0] else "mid" if centroid < edges[1] else "high"
    return f"{CHANNELS[c]}:{band}"


def contexts_of(cfg: EnvConfig, names: Sequence[str], context: str) -> list[str]:
    """The context label of each scenario: its family, or :func:`scenario_context`."""
    if context == "family":
        return list(_families(cfg, names))
    if context != "channel-band":
        raise ConfigError(f"unknown bank context {context!r}; allowed: {list(BANK_CONTEXTS)}")
    from washout_gym.envs.scenarios import ScenarioLibrary

    lib = ScenarioLibrary.from_config(cfg.scenario_config)
    p = cfg.sim.perception
    thr = (*p.otolith_threshold, *p.canal_threshold)
    return [scenario_context(lib.get(n), thr) for n in names]


def run_bank(cfg: TuneConfig, progress: bool = True, overwrite: bool = False) -> TuneResult:
    """Tune one vector per context of ``cfg.bank`` on the TRAINING scenarios, and one
    (labelled :data:`BANK_ALL`) on all of them (lockstep CMA-ES, ``cfg.budget`` evaluations per
    vector) and write ``bank.json`` (each vector's
    label, action, SI parameters, the scenarios it was tuned on, its training and reference
    scores, and its headline on the context's validation scenarios), ``history.csv`` and the
    resolved ``config.yaml`` into ``cfg.output`` (an earlier tuning there replaced only with
    ``overwrite``, as :func:`run_tuning`)."""
    from washout_gym.envs.scenarios import ScenarioLibrary

    env_cfg, names, families, earlier = _prepare(cfg, overwrite)
    lib = ScenarioLibrary.from_config(env_cfg.scenario_config)
    held = [n for n in names if lib.split_of(n) == "heldout"]
    if held:
        raise ConfigError(f"bank tuning: held-out scenario(s) {held[:5]} in the pool; a bank "
                          f"is tuned on training scenarios only")
    t0 = time.perf_counter()
    labels = contexts_of(env_cfg, names, cfg.bank)
    groups: dict[str, list[str]] = {}
    for n, lab in zip(names, labels):
        groups.setdefault(lab, []).append(n)
    fam = dict(zip(names, families))
    problems = [Problem(lab, tuple(ns), tuple(fam[n] for n in ns)) for lab, ns in
                sorted(groups.items())]
    out = _open_output(cfg, earlier, ("bank.json",))  # validated: only now is it written
    # and one vector for every training scenario (the static tuning's problem): the bank's
    # fallback, the vector an env with ``action_bank.default: all`` starts from
    everything = Problem(BANK_ALL, tuple(names), tuple(fam[n] for n in names))
    if cfg.switch_in_s:
        # first the vector for everything (from rest), then each context's switched in from it
        base, history, interrupted = tune_lockstep(
            env_cfg, [everything], cfg.objective, cfg.budget, cfg.population, cfg.sigma0,
            cfg.seed + len(problems), progress, desc="CMA-ES bank (all)",
            penalties=cfg.penalty())
        prefix = base[0].action

        def switched(c: EnvConfig, ns: Sequence[str]) -> SwitchInScorer:
            return SwitchInScorer(c, ns, prefix, cfg.switch_in_s)

        results, more, stopped = tune_lockstep(
            env_cfg, problems, cfg.objective, cfg.budget, cfg.population, cfg.sigma0, cfg.seed,
            progress, desc=f"CMA-ES bank ({len(problems)} vectors, switched in)",
            scorer_of=switched, penalties=cfg.penalty())
        results, history, interrupted = results + base, history + more, interrupted or stopped
    else:
        problems.append(everything)
        results, history, interrupted = tune_lockstep(
            env_cfg, problems, cfg.objective, cfg.budget, cfg.population, cfg.sigma0,
            cfg.seed, progress, desc=f"CMA-ES bank ({len(problems)} vectors)",
            penalties=cfg.penalty())
    validation = _bank_validation(cfg, env_cfg, lib, results)
    names_a = [p.name for p in env_cfg.action]
    vectors = []
    for r, val in zip(results, validation):
        params = action_to_params(env_cfg, r.action[None])[0]
        vectors.append({
            "label": r.problem.label, "action": [float(x) for x in r.action],
            "params": {n: float(params[PARAM_INDEX[n]]) for n in names_a},
            "scenarios": list(r.problem.names),
            "train_score": -r.score, "reference_score": -r.reference_score,
            "train_perceived_error_rms": float(r.stats["perceived_error_rms"].mean()),
            "reference_perceived_error_rms": float(
                r.reference_stats["perceived_error_rms"].mean()),
            "evaluations": r.evaluations, "validation": val})
    bank = {"format": BANK_FORMAT, "kind": "bank", "context": cfg.bank,
            "objective": cfg.objective, "limit_weight": cfg.limit_weight,
            "action_names": names_a, "env": cfg.env.to_dict(),
            "vectors": vectors,
            "tuner": {"method": "CMA-ES (cma), one per context, lockstep", "seed": cfg.seed,
                      "budget_per_vector": cfg.budget, "population": cfg.population,
                      "switch_in_s": list(cfg.switch_in_s),
                      "sigma0": cfg.sigma0, "interrupted": interrupted,
                      "seconds": time.perf_counter() - t0}}
    path = atomic_write_json(out / "bank.json", bank)
    atomic_write_csv(out / "history.csv", history)
    first = results[0]
    return TuneResult(first.action, -first.score, -first.reference_score, history,
                      interrupted, path, time.perf_counter() - t0)


def _bank_validation(cfg: TuneConfig, env_cfg: EnvConfig, lib: Any,
                     results: list[ProblemResult]) -> list[dict[str, Any] | None]:
    """Each bank vector's headline (``exp(H) - 1``) on the validation scenarios of its own
    context, against the reference drive (None where the context has none)."""
    val = lib.names("validation")
    if not val:
        return [None] * len(results)
    labels = contexts_of(env_cfg, val, cfg.bank)
    fam = _families(env_cfg, val)
    pairs = [(k, n) for k, r in enumerate(results) for n, lab in zip(val, labels)
             if lab == r.problem.label]
    if not pairs:
        return [None] * len(results)
    d = len(env_cfg.action)
    names = [n for _, n in pairs]
    scorer = StaticScorer(env_cfg, names + names)
    acts = np.concatenate([np.array([results[k].action for k, _ in pairs]),
                           np.zeros((len(pairs), d))])
    stats = scorer(acts)
    err, ref = stats["perceived_error_rms"][:len(pairs)], stats["perceived_error_rms"][len(pairs):]
    famof = dict(zip(val, fam))
    out: list[dict[str, Any] | None] = []
    for k in range(len(results)):
        sel = [i for i, (kk, _) in enumerate(pairs) if kk == k]
        if not sel:
            out.append(None)
            continue
        h = float(macro_log_ratio(err[sel], ref[sel], [famof[names[i]] for i in sel]))
        out.append({"scenarios": [names[i] for i in sel], "headline": math.expm1(h),
                    "perceived_error_rms": float(err[sel].mean()),
                    "reference_perceived_error_rms": float(ref[sel].mean())})
    return out


# ---------------------------------------------------------------------------------------------
# Outputs
# ---------------------------------------------------------------------------------------------


def plot_convergence(history: list[dict[str, Any]], path: Path, objective: str = "return"
                     ) -> None:
    """Best-so-far and per-generation objective against evaluations (one problem)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    if history:
        ev = [h["evaluations"] for h in history]
        ax.plot(ev, [h["best_score"] for h in history], label="best so far", lw=2)
        ax.plot(ev, [h["generation_mean"] for h in history], label="generation mean",
                alpha=0.6)
        ax.axhline(history[0]["reference_score"], color="k", ls="--", lw=1,
                   label="reference drive (a = 0)")
    ax.set_xlabel("objective evaluations (candidate vectors)")
    ax.set_ylabel("cost = - mean episode return" if objective == "return"
                  else "headline: macro mean log-ratio vs reference")
    if objective == "return":
        ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_title("CMA-ES static tuning on the training scenarios")
    ax.grid(alpha=0.3)
    ax.legend()
    atomic_save_figure(fig, path)
    plt.close(fig)


def write_washout_yaml(env_cfg: EnvConfig, params: np.ndarray, path: Path, note: str) -> Path:
    """The full parameter vector ``params`` (PARAM_NAMES order) as a washout parameter file
    (the format of ``configs/washout/*.yaml``), so an env config can use the tuned set as its
    ``reference`` (then a = 0 is the tuned vector and a learner acts residually around it)."""
    from washout_gym.envs.util.units import DEG

    def v(name: str) -> float:
        return float(params[PARAM_INDEX[name]])

    data = {
        "name": "tuned-static",
        "description": note,
        "translational": {ax: {"gain": v(f"gain_{ax}"), "omega": v(f"omega_{ax}"),
                               "zeta": v(f"zeta_{ax}"), "kp": v(f"kp_{ax}")}
                          for ax in ("x", "y", "z")},
        "rotational": {ax: {"gain": v(f"gain_{ax}"), "omega": v(f"omega_{ax}"),
                            "kp": v(f"kp_{ax}")} for ax in ("roll", "pitch", "yaw")},
        "tilt": {"gain": v("gain_tilt"), "omega": v("omega_tilt"), "zeta": v("zeta_tilt"),
                 "rate_limit_deg_s": v("tilt_rate_max") / DEG},
    }
    return atomic_write_yaml(path, data, header=f"# {note}\n")



def export_washout(best_json: str | Path) -> Path:
    """The tuned vector of a tuner's ``best.json`` as the washout parameter file ``washout.yaml``
    beside it (:func:`write_washout_yaml`); returns its path."""
    agent = StaticAgent.load(best_json)
    cfg = EnvSpec.from_dict(agent.env_spec).build()
    params = action_to_params(cfg, agent.action[None])[0]
    return write_washout_yaml(cfg, params, Path(best_json).with_name("washout.yaml"),
                              f"tuned static set from {best_json}, training score "
                              f"{agent.train_score}")
