"""Static tuning: CMA-ES over the static action vector (docs/physics.md §9, the strongest non-RL
baseline), as one vector, as a bank of vectors per context, and (see
:mod:`washout_gym.train.oracle`) per scenario.

A candidate vector ``a`` in [-1, 1]^d is scored in the static env variant (one action per
scenario, held for the whole episode) on a group of scenarios, by one of two objectives:

* ``return`` -- the mean episode return over the group (minus the weighted perceived-error
  cost and limit penalties of the env's reward);
* ``headline`` -- the evaluation's headline metric (:mod:`washout_gym.train.headline`): the
  macro-average over the group's scenario families of the mean log-ratio of the candidate's
  perceived-error RMS to the reference drive's (a = 0) on the same scenario; a candidate with
  a stroke violation anywhere is pushed out by :data:`VIOLATION_PENALTY` per scenario share.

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
"""

from __future__ import annotations

import math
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
from washout_gym.envs.config import PARAM_INDEX, Reader, load_yaml
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.errors import ConfigError
from washout_gym.train.headline import macro_log_ratio
from washout_gym.train.run_config import EnvSpec, read_env_spec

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
    source: str = "<defaults>"

    def to_dict(self) -> dict[str, Any]:
        """The config as a JSON-able mapping (its env spec as :meth:`EnvSpec.to_dict`), without
        ``source``."""
        d = asdict(self)
        d["env"] = self.env.to_dict()
        d.pop("source")
        return d


def _switch_times(r: Reader) -> tuple[float, ...]:
    """``switch_in_s``: a list of 1 to 8 times in [0, 3600] s (absent: empty)."""
    v = r.raw("switch_in_s", default=[])
    if not isinstance(v, (list, tuple)) or len(v) > 8:
        raise r.error("switch_in_s", v, "a list of at most 8 times [s]")
    return tuple(r.check_float(f"switch_in_s[{i}]", x, 0.0, 3600.0) for i, x in enumerate(v))


def read_tune_config(path: str | Path | dict[str, Any], **overrides: Any) -> TuneConfig:
    """Read a tune config file (or mapping); ``overrides`` replace top-level keys (None
    values are ignored)."""
    if isinstance(path, dict):
        data, src = dict(path), "<tune config mapping>"
    else:
        data, src = load_yaml(path)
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
        source=src,
    )
    r.finish()
    if not cfg.env.build().static:
        raise r.error("env.config", cfg.env.config,
                      "a static env variant (static: true, e.g. env/spms_static.yaml)")
    return cfg


# ---------------------------------------------------------------------------------------------
# Scoring (scenario, vector) pairs in the static env
# ---------------------------------------------------------------------------------------------

STAT_KEYS: tuple[str, ...] = ("reward", "perceived_error_rms", "guard_activations",
                              "envelope_hits", "stroke_violations")
"""Per-pair results of :meth:`StaticScorer.__call__` (the reward is the episode return)."""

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
        self.buckets = length_buckets(episode_sim_steps(cfg, self.names))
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
            for k in STAT_KEYS[1:]:
                out[k][idx] = np.asarray(info[k], dtype=np.float64)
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
                     families: Sequence[str]) -> Array:
    """Objective (lower is better) of each candidate row: ``stats`` arrays ``(P, S)`` over
    the problem's scenarios, ``ref_error`` ``(S,)`` the reference's perceived-error RMS."""
    if objective == "return":
        return -stats["reward"].mean(axis=1)
    h = macro_log_ratio(stats["perceived_error_rms"], ref_error, families)
    return h + VIOLATION_PENALTY * (stats["stroke_violations"] > 0).mean(axis=1)


def tune_lockstep(cfg: EnvConfig, problems: Sequence[Problem], objective: str, budget: int,
                  population: int, sigma0: float, seed: int, progress: bool = True,
                  desc: str = "CMA-ES", starts: Sequence[Array] = (),
                  scorer_of: Any = None,
                  ) -> tuple[list[ProblemResult], list[dict[str, Any]], bool]:
    """Run one CMA-ES per problem in lockstep (module docstring). Returns the results, the
    history (one row per generation and problem) and whether it was interrupted (Ctrl-C: the
    best vectors so far are returned).

    Every problem first scores the reference (a = 0) and each vector of ``starts``; its
    CMA-ES starts from the best of them (so the result is never worse than any), with
    ``sigma0``. These count against ``budget``. ``scorer_of(cfg, names)`` makes the scorer
    (default :class:`StaticScorer`; :class:`SwitchInScorer` for a bank's context vectors)."""
    import cma

    from washout_gym.envs.progress import Progress

    if objective not in OBJECTIVES:
        raise ConfigError(f"unknown objective {objective!r}; allowed: {list(OBJECTIVES)}")
    d = len(cfg.action)
    make = scorer_of or StaticScorer
    t0 = time.perf_counter()
    unique = list(dict.fromkeys(n for p in problems for n in p.names))
    ref_stats_all = make(cfg, unique)(np.zeros((len(unique), d)))
    pos = {n: i for i, n in enumerate(unique)}
    ref_stats = [{k: v[[pos[n] for n in p.names]] for k, v in ref_stats_all.items()}
                 for p in problems]
    ref_err = [s["perceived_error_rms"] for s in ref_stats]
    ref_score = [float(objective_values(objective, {k: v[None] for k, v in s.items()},
                                        e, p.families)[0])
                 for s, e, p in zip(ref_stats, ref_err, problems)]
    best = [np.zeros(d) for _ in problems]
    best_score = list(ref_score)
    best_stats = [dict(s) for s in ref_stats]
    for x in starts:
        x = np.clip(np.asarray(x, dtype=np.float64).reshape(d), -1.0, 1.0)
        st_all = make(cfg, unique)(np.repeat(x[None], len(unique), axis=0))
        for g, p in enumerate(problems):
            st = {k: v[[pos[n] for n in p.names]] for k, v in st_all.items()}
            sc = float(objective_values(objective, {k: v[None] for k, v in st.items()},
                                        ref_err[g], p.families)[0])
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
                scores = objective_values(objective, st, ref_err[g], p.families)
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


def _start(cfg: TuneConfig) -> tuple[Path, EnvConfig, list[str]]:
    """The output folder (with the resolved ``config.yaml`` written), the env config and the
    scenarios of a tuning run."""
    from washout_gym.envs.episodes import scenario_pool

    out = Path(cfg.output)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_yaml(out / "config.yaml", cfg.to_dict(),
                      header=f"# resolved tune config (from {cfg.source})\n")
    env_cfg = cfg.env.build()
    return out, env_cfg, scenario_pool(env_cfg)


def run_tuning(cfg: TuneConfig, progress: bool = True) -> TuneResult:
    """Run CMA-ES and write ``best.json``, ``washout.yaml``, ``history.csv``,
    ``convergence.png`` and the resolved ``config.yaml`` into ``cfg.output`` (atomically,
    also when interrupted). With ``cfg.bank`` set, tunes a bank instead (:func:`run_bank`)
    and returns the result of its first vector (its file is ``bank.json``)."""
    if cfg.bank != "none":
        return run_bank(cfg, progress=progress)
    out, env_cfg, names = _start(cfg)
    t0 = time.perf_counter()
    problem = Problem("all", tuple(names), _families(env_cfg, names))
    (res,), history, interrupted = tune_lockstep(env_cfg, [problem], cfg.objective,
                                                 cfg.budget, cfg.population, cfg.sigma0,
                                                 cfg.seed, progress)
    sign = -1.0  # scores are minimised; the result reports "higher is better"
    params = env_cfg.action_to_params(res.action[None])[0]
    agent = StaticAgent(
        res.action, tuple(p.name for p in env_cfg.action), name="tuned",
        params={p.name: float(params[PARAM_INDEX[p.name]]) for p in env_cfg.action},
        train_score=sign * res.score, env_spec=cfg.env.to_dict(),
        extra={"reference_score": sign * res.reference_score, "objective": cfg.objective,
               "training_scenarios": list(names),
               "tuner": {"method": "CMA-ES (cma)", "seed": cfg.seed, "budget": cfg.budget,
                         "population": cfg.population, "sigma0": cfg.sigma0,
                         "evaluations": res.evaluations, "interrupted": interrupted}})
    agent_path = agent.save(out / "best.json")
    write_washout_yaml(env_cfg, params, out / "washout.yaml",
                       f"CMA-ES static tuning ({cfg.source}), training score "
                       f"{sign * res.score:.6g}")
    atomic_write_csv(out / "history.csv", history)
    plot_convergence(history, out / "convergence.png", cfg.objective)
    return TuneResult(res.action, sign * res.score, sign * res.reference_score, history,
                      interrupted, agent_path, time.perf_counter() - t0)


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


def run_bank(cfg: TuneConfig, progress: bool = True) -> TuneResult:
    """Tune one vector per context of ``cfg.bank`` on the TRAINING scenarios, and one
    (labelled :data:`BANK_ALL`) on all of them (lockstep CMA-ES, ``cfg.budget`` evaluations per
    vector) and write ``bank.json`` (each vector's
    label, action, SI parameters, the scenarios it was tuned on, its training and reference
    scores, and its headline on the context's validation scenarios), ``history.csv`` and the
    resolved ``config.yaml`` into ``cfg.output``."""
    from washout_gym.envs.scenarios import ScenarioLibrary

    out, env_cfg, names = _start(cfg)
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
    fam = dict(zip(names, _families(env_cfg, names)))
    problems = [Problem(lab, tuple(ns), tuple(fam[n] for n in ns)) for lab, ns in
                sorted(groups.items())]
    # and one vector for every training scenario (the static tuning's problem): the bank's
    # fallback, the vector an env with ``action_bank.default: all`` starts from
    everything = Problem(BANK_ALL, tuple(names), tuple(fam[n] for n in names))
    if cfg.switch_in_s:
        # first the vector for everything (from rest), then each context's switched in from it
        base, history, interrupted = tune_lockstep(
            env_cfg, [everything], cfg.objective, cfg.budget, cfg.population, cfg.sigma0,
            cfg.seed + len(problems), progress, desc="CMA-ES bank (all)")
        prefix = base[0].action

        def switched(c: EnvConfig, ns: Sequence[str]) -> SwitchInScorer:
            return SwitchInScorer(c, ns, prefix, cfg.switch_in_s)

        results, more, stopped = tune_lockstep(
            env_cfg, problems, cfg.objective, cfg.budget, cfg.population, cfg.sigma0, cfg.seed,
            progress, desc=f"CMA-ES bank ({len(problems)} vectors, switched in)",
            scorer_of=switched)
        results, history, interrupted = results + base, history + more, interrupted or stopped
    else:
        problems.append(everything)
        results, history, interrupted = tune_lockstep(
            env_cfg, problems, cfg.objective, cfg.budget, cfg.population, cfg.sigma0,
            cfg.seed, progress, desc=f"CMA-ES bank ({len(problems)} vectors)")
    validation = _bank_validation(cfg, env_cfg, lib, results)
    names_a = [p.name for p in env_cfg.action]
    vectors = []
    for r, val in zip(results, validation):
        params = env_cfg.action_to_params(r.action[None])[0]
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
            "objective": cfg.objective, "action_names": names_a, "env": cfg.env.to_dict(),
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
    from washout_gym.envs.units import DEG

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
    params = cfg.action_to_params(agent.action[None])[0]
    return write_washout_yaml(cfg, params, Path(best_json).with_name("washout.yaml"),
                              f"tuned static set from {best_json}, training score "
                              f"{agent.train_score}")
