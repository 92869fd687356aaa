"""Closed-loop policy search (issue 18, item 3): CMA-ES over a small causal linear policy
(:class:`~washout_gym.agents.policy.PolicyAgent`) that acts every decision around the tuned
static vector, scored on the tuner's own training headline plus the shared limit-use penalty
and a limit-use budget, selected generation by generation on the validation split.

The env (``env:``, default ``env/spms_tuned.yaml``) maps ``a = 0`` to the tuned vector (its
``reference`` is a static agent file; ranges centred on it with ``span``), so the zero policy
``W = 0, b = 0`` is the tuned vector exactly and the search is warm-started there. Candidate
``k`` acts ``a = clip(W_k z + b_k, -1, 1)`` on the standardised features ``z`` (observation
blocks, default the cue features and the cab's pose and velocity), their mean and std measured
on the zero policy's training decisions (std floored at ``policy.std_floor``).

**Objective** (lower is better), over the training scenarios' first ``max_episode_steps``
decisions (the tuner's window)::

    J = H + 10 x (share of scenarios with a stroke violation)
          + limit_weight x macro mean L                       (envs/limits.py, issue 22)
          + budget.weight x sum over r in {envelope hits/min, guarded steps/min}
                max(0, r / r_base - (1 + budget.tolerance))

H the macro mean over families of log(perceived-error RMS / the reference drive's) (the
tuner's headline, against ``headline_reference``, the evaluation's reference drive), L the limit
use, r the macro mean over families of each rate per minute of flight and r_base the zero
policy's (the tuned vector's) on the same scenarios (at least :data:`RATE_FLOOR_PER_MIN`).
With the default budget (tolerance 0.1, weight 1) a policy that uses the limits 20 % more
than the tuned vector pays 0.1 in log-ratio: it has to buy a 10 % fidelity gain with it.

**Population scorer** (:class:`PopulationScorer`): K candidate policies x S scenarios flown
as K*S members of one native vector env, the K policies applied batched in numpy
(:func:`~washout_gym.agents.policy.linear_actions`), returning per-episode perceived error and
limit use ``(K, S)``.

**Selection**: after every generation the distribution's mean and the generation's best
candidate are flown on the validation scenarios (the same window and objective, the budget
against the zero policy's validation rates); the policy kept is the best of them on
validation (the zero policy is the first such candidate, so the result is never worse on
validation than the tuned vector). Held-out scenarios are never flown: a pool holding one is an
error, and the scenarios flown are recorded (:attr:`PolicySearchResult.flown`).

Config (``configs/tune/policy.yaml``), read strictly::

    env: {config: env/spms_tuned.yaml, overrides: {decision_interval: 0.5, max_episode_steps: 60}}
    headline_reference: washout/reference_spms.yaml   # the headline's denominator drive
    policy:
      features: [cue_features, pose, velocity]   # observation blocks read
      outputs: all                               # or a list of action entries driven
      std_floor: 0.05
    search: {seed: 0, generations: 40, population: 24, sigma0: 0.05, diagonal: true}
    objective:
      limit_weight: 0.0                           # x macro mean L (envs/limits.py)
      budget: {tolerance: 0.1, weight: 1.0}       # rates vs the tuned vector's
    validation: {scenarios: []}                   # explicit names (default: the split)
    output: runs/policy/s0

Outputs in ``output``: ``policy.json`` (the selected agent, data only, written after every
generation: a usable checkpoint), ``checkpoint.json`` (the CMA-ES mean, step size and
diagonal scales, for ``--resume``), ``history.csv`` and the resolved ``config.yaml``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.io import atomic_write_csv, atomic_write_json, atomic_write_yaml
from washout_gym.agents.policy import (
    PolicyAgent,
    action_entry_names,
    feature_index,
    linear_actions,
)
from washout_gym.envs.config import Reader, load_yaml
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.config.paths import file_sha256, recorded_path, resolve_path
from washout_gym.envs.limits import LimitPenalty, check_limit_weight
from washout_gym.envs.util.errors import ConfigError
from washout_gym.envs.util.reading import read_json
from washout_gym.train.common.headline import macro_log_ratio, macro_mean
from washout_gym.train.common.output_folder import check_output_folder, remove_earlier
from washout_gym.train.common.run_config import EnvSpec, read_env_spec, with_reference
from washout_gym.train.tuning.static import VIOLATION_PENALTY, limit_rates, load_scenarios

Array = NDArray[np.float64]

SCORE_KEYS: tuple[str, ...] = ("perceived_error_rms", "envelope_hits", "guard_activations",
                               "stroke_violations", "steps")
"""Per-episode results of :meth:`PopulationScorer.__call__` (counts of sim steps; ``steps`` the
episode's sim steps)."""

RATE_FLOOR_PER_MIN = 1.0
"""The budget's base rate is at least this [1/min]: where the tuned vector (nearly) never
touches a limit, up to ``1 + tolerance`` events per minute are within budget."""

DEFAULT_FEATURES: tuple[str, ...] = ("cue_features", "pose", "velocity")
"""The observation blocks the policy reads by default: the aircraft cues' context and the
cab's own state."""


@dataclass(frozen=True)
class Budget:
    """The limit-use budget: tolerance (relative, 0.1 = 10 % above the tuned vector's rates)
    and weight [log-ratio per unit of relative excess]."""

    tolerance: float = 0.1
    weight: float = 1.0


@dataclass(frozen=True)
class PolicyConfig:
    """A policy search (see the module docstring for the file format)."""

    env: EnvSpec = field(default_factory=lambda: EnvSpec("pkg:env/spms_tuned.yaml"))
    headline_reference: str = "pkg:washout/reference_spms.yaml"
    features: tuple[str, ...] = DEFAULT_FEATURES
    outputs: tuple[str, ...] | None = None
    """The action entries the policy drives (None: all)."""
    std_floor: float = 0.05
    seed: int = 0
    generations: int = 40
    population: int = 24
    sigma0: float = 0.05
    diagonal: bool = True
    limit_weight: float = 0.0
    budget: Budget = field(default_factory=Budget)
    validation: tuple[str, ...] = ()
    output: str = "runs/policy/s0"
    source: str = "<defaults>"
    given: str = ""
    """The config file as the caller named it (``--policy``; "" for a mapping): what the
    search's files record when it lies outside the working directory
    (:func:`~washout_gym.envs.config.paths.recorded_path`)."""

    def to_dict(self) -> dict[str, Any]:
        """The config as a JSON-able mapping (without ``source`` and ``given``)."""
        d = asdict(self)
        d["env"] = self.env.to_dict()
        d.pop("source")
        d.pop("given")
        d["features"] = list(self.features)
        d["outputs"] = None if self.outputs is None else list(self.outputs)
        d["validation"] = list(self.validation)
        return d


def _names(r: Reader, key: str, what: str, empty_ok: bool = False
           ) -> tuple[str, ...] | None:
    """A list of distinct names at ``key``; None for absent or ``'all'`` (and ``[]`` when
    ``empty_ok``)."""
    v = r.raw(key, default=None)
    if v is None or v == "all" or (empty_ok and v == []):
        return None
    if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v) or \
            len(set(v)) != len(v):
        raise r.error(key, v, f"'all' or a non-empty list of distinct {what}")
    return tuple(v)


def read_policy_config(path: str | Path | dict[str, Any], *, reference: str | None = None,
                       **overrides: Any) -> PolicyConfig:
    """Read a policy-search config file (or mapping); ``overrides`` replace ``output`` and the
    ``search`` keys ``seed``, ``generations``, ``population`` (None values are ignored);
    ``reference`` sets ``env.overrides.reference`` (the static vector the env is centred on and
    a = 0 stands for; an absolute path, or one relative to the config's folder)."""
    if isinstance(path, dict):
        data, src, given = dict(path), "<policy config mapping>", ""
    else:
        data, src = load_yaml(path)
        given = os.fspath(path)
    data = with_reference(data, reference)
    r = Reader(data, src)
    env = read_env_spec(r.sub("env"), "pkg:env/spms_tuned.yaml")
    headline_ref = r.path("headline_reference", default="pkg:washout/reference_spms.yaml",
                          what="washout parameter file")
    p = r.sub("policy") if r.has("policy") else Reader({}, src, "policy.", r.base)
    features = _names(p, "features", "observation block names")
    outputs = _names(p, "outputs", "action entry names")
    std_floor = p.float("std_floor", 1e-6, 1e3, default=0.05)
    p.finish()
    s = r.sub("search") if r.has("search") else Reader({}, src, "search.", r.base)
    search = {k: v for k, v in overrides.items() if k in ("seed", "generations", "population")
              and v is not None}
    seed = s.int("seed", 0, 2**31 - 1, default=0)
    generations = s.int("generations", 1, 10**6, default=40)
    population = s.int("population", 2, 10**4, default=24)
    sigma0 = s.float("sigma0", 0.0, 10.0, lo_open=True, default=0.05)
    diagonal = s.bool("diagonal", default=True)
    s.finish()
    o = r.sub("objective") if r.has("objective") else Reader({}, src, "objective.", r.base)
    limit_weight = check_limit_weight(o.raw("limit_weight", default=0.0),
                                      f"{src}: key 'objective.limit_weight'")
    b = o.sub("budget") if o.has("budget") else Reader({}, src, "objective.budget.", r.base)
    budget = Budget(b.float("tolerance", 0.0, 100.0, default=0.1),
                    b.float("weight", 0.0, 1e6, default=1.0))
    b.finish()
    o.finish()
    v = r.sub("validation") if r.has("validation") else Reader({}, src, "validation.", r.base)
    val = _names(v, "scenarios", "validation scenario names", empty_ok=True) or ()
    v.finish()
    output = overrides.get("output") or r.str("output", default="runs/policy/s0")
    if overrides.get("output"):
        r.raw("output", default=None)
    r.finish()
    cfg = PolicyConfig(env, headline_ref, features or DEFAULT_FEATURES, outputs, std_floor,
                       int(search.get("seed", seed)), int(search.get("generations", generations)),
                       int(search.get("population", population)), sigma0, diagonal,
                       limit_weight, budget, val, output, src, given)
    built = env.build()
    if built.static:
        raise ConfigError(f"{src}: key 'env.config': {env.config!r} is a static env variant; "
                          f"the policy acts every decision: a dynamic env (static: false, "
                          f"e.g. env/spms_tuned.yaml)")
    entries = action_entry_names(built)
    if outputs is not None:
        unknown = [n for n in outputs if n not in entries]
        if unknown:
            raise ConfigError(f"{src}: key 'policy.outputs': {unknown} are not action entries "
                              f"of env {built.name!r}; allowed: 'all' or names from "
                              f"{list(entries)}")
    from washout_gym.envs.util.errors import CheckpointError

    try:
        feature_index(built, cfg.features)
    except CheckpointError as exc:
        raise ConfigError(f"{src}: key 'policy.features': {exc}") from None
    return cfg


# ---------------------------------------------------------------------------------------------
# The population scorer
# ---------------------------------------------------------------------------------------------


class PopulationScorer:
    """K linear policies x the scenarios ``names`` as K*S members of one native vector env
    (member ``k * S + s`` is policy k on scenario s), the policies applied batched
    (:func:`~washout_gym.agents.policy.linear_actions`); no Python loop over members.

    Args:
        cfg: a dynamic env config (its pool is replaced by ``names``).
        names: the S scenarios. population: K. index: ``(F,)`` the observation entries read.
        mean, std: ``(F,)`` their standardisation.
    """

    def __init__(self, cfg: EnvConfig, names: Sequence[str], population: int,
                 index: NDArray[np.intp], mean: Array, std: Array) -> None:
        from washout_gym.envs.vector_env import WashoutTuningVectorEnv

        self.names = list(names)
        self.k = int(population)
        self.index, self.mean, self.std = index, mean, std
        self.env = WashoutTuningVectorEnv(self.k * len(self.names),
                                          load_scenarios(cfg, list(dict.fromkeys(self.names))))
        self.a = cfg.action_size
        self.member_sim_steps = 0
        self.seconds = 0.0

    def __call__(self, weight: Array, bias: Array, collect: bool = False
                 ) -> dict[str, Array]:
        """Fly ``weight`` ``(K, A, F)``, ``bias`` ``(K, A)``: per-episode :data:`SCORE_KEYS`
        arrays ``(K, S)``; with ``collect``, also ``"features"`` ``(n, F)`` the raw features
        of every live decision (for the standardisation)."""
        from washout_gym.envs.physics.metrics import summarise

        t0 = time.perf_counter()
        k, s = self.k, len(self.names)
        env = self.env
        obs, _ = env.reset(seed=0, options={"scenario": self.names * k})
        done = np.zeros(k * s, dtype=bool)
        out = {key: np.zeros(k * s) for key in SCORE_KEYS}
        seen: list[Array] = []
        while not done.all():
            x = np.asarray(obs, dtype=np.float64)[:, self.index]
            if collect:
                seen.append(x[~done])
            z = ((x - self.mean) / self.std).reshape(k, s, -1)
            act = linear_actions(weight, bias, z).reshape(k * s, self.a)
            obs, _, term, trunc, _ = env.step(act)
            ended = np.flatnonzero((term | trunc) & ~done)
            if ended.size:
                m = summarise(env.batch.state["episode"][ended])
                for key in SCORE_KEYS:
                    out[key][ended] = np.asarray(getattr(m, key), dtype=np.float64)
                done[ended] = True
        self.member_sim_steps += int(out["steps"].sum())
        self.seconds += time.perf_counter() - t0
        res = {key: v.reshape(k, s) for key, v in out.items()}
        if collect:
            res["features"] = np.concatenate(seen)
        return res


# ---------------------------------------------------------------------------------------------
# The objective
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Objective:
    """The penalised objective of the module docstring on one set of scenarios: the reference
    drive's errors, the families, the zero policy's rates (the budget's base), the penalty."""

    ref_error: Array
    families: tuple[str, ...]
    base_rates: tuple[float, float]
    penalty: LimitPenalty
    substeps: int
    dt: float
    budget: Budget

    def rates(self, stats: dict[str, Array]) -> tuple[Array, Array]:
        """``(K,)`` macro mean envelope hits and guarded sim steps per minute."""
        env_min, guard_min = limit_rates(stats, self.dt)
        return macro_mean(env_min, self.families), macro_mean(guard_min, self.families)

    def parts(self, stats: dict[str, Array]) -> dict[str, Array]:
        """``(K,)`` each: ``headline_log`` H, ``violations`` (share), ``limit_use`` (macro
        mean L), ``envelope_per_min``, ``guarded_per_min``, ``excess`` (the budget's), and
        ``objective`` J."""
        h = macro_log_ratio(stats["perceived_error_rms"], self.ref_error, self.families)
        viol = (stats["stroke_violations"] > 0).mean(axis=1)
        use = macro_mean(self.penalty.use_of(stats, self.substeps), self.families)
        env_r, guard_r = self.rates(stats)
        excess = np.zeros_like(h)
        for r, base in zip((env_r, guard_r), self.base_rates):
            excess += np.maximum(0.0, r / max(base, RATE_FLOOR_PER_MIN)
                                 - (1.0 + self.budget.tolerance))
        j = h + VIOLATION_PENALTY * viol + self.penalty.weight * use + \
            self.budget.weight * excess
        return {"headline_log": h, "violations": viol, "limit_use": use,
                "envelope_per_min": env_r, "guarded_per_min": guard_r, "excess": excess,
                "objective": j}


# ---------------------------------------------------------------------------------------------
# The search
# ---------------------------------------------------------------------------------------------


@dataclass
class PolicySearchResult:
    """The selected policy's file, its training and validation objective parts (floats), the
    zero policy's (the tuned vector's) the same, the history (one row per generation), the
    scenarios flown, the member-sim-steps per second, the seconds spent and whether it was
    interrupted."""

    agent_path: Path
    train: dict[str, float]
    validation: dict[str, float]
    base_train: dict[str, float]
    base_validation: dict[str, float]
    history: list[dict[str, Any]]
    flown: set[str]
    member_steps_per_s: float
    seconds: float
    interrupted: bool
    generation: int


def search_record(config: dict[str, Any]) -> dict[str, Any]:
    """A policy config's mapping as the agent file records it: without its env (the file's own
    ``env`` holds it, paths portable and hashed) and with the headline reference named by
    ``pkg:NAME`` or its file name only, so that the file carries no machine paths."""
    out = {k: v for k, v in config.items() if k != "env"}
    ref = str(out.get("headline_reference", ""))
    if ref and not ref.startswith("pkg:"):
        out["headline_reference"] = Path(ref).name
    return out


def _split_names(cfg: PolicyConfig, env_cfg: EnvConfig) -> tuple[list[str], list[str], Any]:
    """The training pool, the validation scenarios and the library; a ConfigError when a
    held-out scenario is among them, or a training scenario is not in the train split."""
    from washout_gym.envs.episodes import scenario_pool
    from washout_gym.envs.scenarios import ScenarioLibrary

    lib = ScenarioLibrary.from_config(env_cfg.scenario_config)
    train = list(scenario_pool(env_cfg))
    val = list(cfg.validation) or lib.names("validation")
    bad_t = [n for n in train if lib.split_of(n) != "train"]
    bad_v = [n for n in val if lib.split_of(n) != "validation"]
    if bad_t:
        raise ConfigError(f"{cfg.source}: the policy search trains on training scenarios only; "
                          f"{bad_t[:5]} of the env's pool are not (splits "
                          f"{sorted({lib.split_of(n) for n in bad_t})})")
    if bad_v:
        raise ConfigError(f"{cfg.source}: key 'validation.scenarios': {bad_v[:5]} are not "
                          f"validation scenarios; selection uses the validation split only")
    if not val:
        raise ConfigError(f"{cfg.source}: no validation scenarios to select on")
    return train, val, lib


def _floats(parts: dict[str, Array], i: int) -> dict[str, float]:
    return {k: float(v[i]) for k, v in parts.items()}


def run_policy_search(cfg: PolicyConfig, progress: bool = True, resume: bool = False,
                      overwrite: bool = False) -> PolicySearchResult:
    """Run the search of the module docstring and write its outputs into ``cfg.output``
    (the selected ``policy.json`` after every generation; Ctrl-C stops after writing it).
    An output folder that holds an earlier search is continued (``resume``) or replaced
    (``overwrite``), never silently; one holding another command's output is refused
    (:mod:`washout_gym.train.common.output_folder`); nothing is written before the config,
    the env, the splits and a resumed checkpoint have been checked."""
    import cma

    from washout_gym.envs.util.progress import Progress

    t0 = time.perf_counter()
    out = Path(cfg.output)
    env_cfg = cfg.env.build()
    train, val, lib = _split_names(cfg, env_cfg)
    earlier = check_output_folder(out, "policy", overwrite=overwrite, resume=resume,
                                  config=cfg.source)
    fam_t = tuple(lib.entry(n).family for n in train)
    fam_v = tuple(lib.entry(n).family for n in val)
    entries = action_entry_names(env_cfg)
    driven = np.array([cfg.outputs is None or n in cfg.outputs for n in entries])
    index = feature_index(env_cfg, cfg.features)
    n_f, n_a = index.size, len(entries)
    flown: set[str] = set()

    # the headline's denominators: the reference drive (a = 0 in an env whose reference is it)
    ref_cfg = cfg.env.build(reference=cfg.headline_reference)
    zeros_f = np.zeros(n_f)
    ones_f = np.ones(n_f)
    ref_err = {}
    for label, names in (("train", train), ("validation", val)):
        st = PopulationScorer(ref_cfg, names, 1, index, zeros_f, ones_f)(
            np.zeros((1, n_a, n_f)), np.zeros((1, n_a)))
        ref_err[label] = st["perceived_error_rms"][0]
        flown.update(names)
    # the zero policy (the tuned vector): its rates (the budget's base) and the features' scale
    zero_t = PopulationScorer(env_cfg, train, 1, index, zeros_f, ones_f)(
        np.zeros((1, n_a, n_f)), np.zeros((1, n_a)), collect=True)
    feats = zero_t.pop("features")
    mean = feats.mean(axis=0)
    std = np.maximum(feats.std(axis=0), cfg.std_floor)
    zero_v = PopulationScorer(env_cfg, val, 1, index, mean, std)(
        np.zeros((1, n_a, n_f)), np.zeros((1, n_a)))
    penalty = LimitPenalty.of(env_cfg.reward, cfg.limit_weight)

    def objective(err: Array, fam: tuple[str, ...], base: dict[str, Array]) -> Objective:
        o = Objective(err, fam, (0.0, 0.0), penalty, env_cfg.substeps, env_cfg.sim.dt,
                      cfg.budget)
        e, g = o.rates(base)
        return Objective(err, fam, (float(e[0]), float(g[0])), penalty, env_cfg.substeps,
                         env_cfg.sim.dt, cfg.budget)

    obj_t = objective(ref_err["train"], fam_t, zero_t)
    obj_v = objective(ref_err["validation"], fam_v, zero_v)
    base_train = _floats(obj_t.parts(zero_t), 0)
    base_val = _floats(obj_v.parts(zero_v), 0)

    n_w = int(driven.sum()) * n_f
    dim = n_w + int(driven.sum())
    scale = 1.0 / math.sqrt(n_f + 1)

    def unpack(x: Array) -> tuple[Array, Array]:
        """``(K, dim)`` CMA-ES coordinates -> ``(K, A, F)`` weights and ``(K, A)`` biases."""
        x = np.atleast_2d(x) * scale
        w = np.zeros((x.shape[0], n_a, n_f))
        b = np.zeros((x.shape[0], n_a))
        w[:, driven] = x[:, :n_w].reshape(x.shape[0], -1, n_f)
        b[:, driven] = x[:, n_w:]
        return w, b

    x0 = np.zeros(dim)
    selected = x0
    state: dict[str, Any] = {}
    sigma0 = cfg.sigma0
    stds = None
    start_gen = 0
    ckpt = out / "checkpoint.json"
    if resume:
        state = read_json(ckpt, "policy-search checkpoint", ConfigError)
        if not isinstance(state, dict) or len(state.get("mean", [])) != dim:
            raise ConfigError(f"--resume: {ckpt} is not a checkpoint of this search (expected "
                              f"a mean of {dim} coordinates)")
        x0 = np.asarray(state["mean"], dtype=np.float64)
        sigma0 = float(state["sigma"])
        stds = np.asarray(state["stds"], dtype=np.float64)
        start_gen = int(state["generation"])
        selected = np.asarray(state.get("selected", x0), dtype=np.float64)
    out.mkdir(parents=True, exist_ok=True)  # validated: only now is the folder written
    if not resume:  # a new search: the earlier one's checkpoint must not be resumed with it
        remove_earlier(out, earlier, keep=("config.yaml",))
    atomic_write_yaml(out / "config.yaml", cfg.to_dict(), header=f"# resolved policy-search "
                      f"config (from {recorded_path(cfg.given, cfg.source)})\n")
    opts: dict[str, Any] = {"popsize": cfg.population, "seed": cfg.seed + 1 + start_gen,
                            "verbose": -9, "CMA_diagonal": cfg.diagonal}
    if stds is not None:
        opts["CMA_stds"] = stds
    es = cma.CMAEvolutionStrategy(x0, sigma0, opts)
    scorer = PopulationScorer(env_cfg, train, cfg.population, index, mean, std)
    vscorer = PopulationScorer(env_cfg, val, 2, index, mean, std)
    flown.update(train)
    flown.update(val)

    best_x = selected.copy() if resume else np.zeros(dim)
    best_gen = int(state.get("selected_generation", start_gen)) if resume else 0
    best_w, best_b = unpack(best_x)
    best_v_stats = vscorer(np.concatenate([best_w, best_w]), np.concatenate([best_b, best_b]))
    best_v = _floats(obj_v.parts({k: v[:1] for k, v in best_v_stats.items()}), 0)
    best_t = base_train
    if resume:
        best_t = _floats(obj_t.parts(PopulationScorer(env_cfg, train, 1, index, mean, std)(
            best_w, best_b)), 0)
    history: list[dict[str, Any]] = []
    base_sha = file_sha256(resolve_path(env_cfg.reference.source))

    def save() -> Path:
        w, b = unpack(best_x)
        agent = PolicyAgent(
            w[0], b[0], mean, std, cfg.features, entries,
            tuple(p.name for p in env_cfg.action), name="policy",
            env_spec=cfg.env.to_dict(),
            search={"method": "CMA-ES (cma), sep-CMA" if cfg.diagonal else "CMA-ES (cma)",
                    "config": search_record(cfg.to_dict()), "generation": best_gen,
                    "generations_run": start_gen + len(history),
                    "evaluations": (start_gen + len(history)) * cfg.population,
                    "dimensions": dim, "coordinate_scale": scale,
                    "base": {"file": Path(env_cfg.reference.source).name, "sha256": base_sha},
                    "objective": {"limit_penalty": penalty.to_dict(),
                                  "budget": asdict(cfg.budget),
                                  "violation_penalty": VIOLATION_PENALTY},
                    "train": best_t, "validation": best_v, "base_train": base_train,
                    "base_validation": base_val,
                    "training_scenarios": list(train), "validation_scenarios": list(val),
                    "interrupted": interrupted, "seconds": round(time.perf_counter() - t0, 1)})
        path = agent.save(out / "policy.json")
        atomic_write_json(ckpt, {"generation": start_gen + len(history),
                                 "mean": [float(v) for v in es.mean],
                                 "sigma": float(es.sigma),
                                 "stds": [float(v) for v in np.asarray(es.stds) / es.sigma],
                                 "selected": [float(v) for v in best_x],
                                 "selected_generation": best_gen})
        if history:
            atomic_write_csv(out / "history.csv", history)
        return path

    interrupted = False
    bar = Progress(cfg.generations, "policy search", "generations", enabled=progress)
    try:
        for g in range(start_gen + 1, start_gen + cfg.generations + 1):
            xs = np.array(es.ask())
            w, b = unpack(xs)
            st = scorer(w, b)
            parts = obj_t.parts(st)
            es.tell(list(xs), list(parts["objective"]))
            j = int(np.argmin(parts["objective"]))
            cand = np.stack([np.asarray(es.mean), xs[j]])
            cw, cb = unpack(cand)
            vparts = obj_v.parts(vscorer(cw, cb))
            i = int(np.argmin(vparts["objective"]))
            if vparts["objective"][i] < best_v["objective"]:
                best_x, best_gen = cand[i].copy(), g
                best_v = _floats(vparts, i)
                if i == 1:
                    best_t = _floats(parts, j)
                else:
                    mw, mb = unpack(cand[:1])
                    tmp = PopulationScorer(env_cfg, train, 1, index, mean, std)(mw, mb)
                    best_t = _floats(obj_t.parts(tmp), 0)
            rate = scorer.member_sim_steps / max(scorer.seconds, 1e-9)
            history.append({
                "generation": g, "evaluations": g * cfg.population,
                "train_best": float(parts["objective"][j]),
                "train_mean": float(parts["objective"].mean()),
                "train_best_headline": math.expm1(float(parts["headline_log"][j])),
                "validation_mean_objective": float(vparts["objective"][0]),
                "validation_best_objective": float(vparts["objective"][1]),
                "selected_validation_objective": best_v["objective"],
                "selected_generation": best_gen, "sigma": float(es.sigma),
                "member_sim_steps_per_s": rate, "seconds": time.perf_counter() - t0})
            save()
            bar.update(1)
            bar.set_postfix(train=f"{parts['objective'][j]:.4f}",
                            val=f"{best_v['objective']:.4f}",
                            base_val=f"{base_val['objective']:.4f}",
                            steps_s=f"{rate:,.0f}")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    path = save()
    rate = scorer.member_sim_steps / max(scorer.seconds, 1e-9)
    return PolicySearchResult(path, best_t, best_v, base_train, base_val, history, flown, rate,
                              time.perf_counter() - t0, interrupted, best_gen)
