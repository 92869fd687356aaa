"""Fitting a context agent (:mod:`washout_gym.agents.context`): which bank vector suits the
flight so far, learned from the training scenarios' hindsight.

1. Every bank vector is flown on every training (and validation) scenario as a static drive,
   with the reference drive beside it: ``c[s, k] = log(e_k,s / e_ref,s) + limit_weight *
   L_k,s``, e the episode's perceived-error RMS (the headline's per-episode term,
   docs/physics.md §9.4) and L its limit use (:class:`~washout_gym.envs.limits.LimitPenalty`,
   the reward's limit-hit term; ``limit_weight`` 0 by default: the log-ratio alone).
2. The cue features (docs/physics.md §8.4) are computed at every decision of every scenario,
   exactly as the env's observation shows them (float32, scaled, clipped).
   With a bank holding an ``all`` vector, the agent flies it for the first ``warmup_s`` and
   the costs are those of each vector switched in from it at that time (as the agent uses
   them); the features are those of the decisions after the warm-up.
3. A tanh MLP maps features to K logits; its loss is the expected cost of the vector it would
   pick, ``sum_s w_s mean_t sum_k softmax(f(x_s,t))_k c[s, k]``, with ``w_s`` making every
   family weigh the same (as the headline does). Full-batch Adam.
4. The network kept is the one with the lowest loss on the VALIDATION scenarios (held-out
   scenarios are never read); its validation headline, flown in the env as the agent acts
   (the choice changing along the flight), is recorded in the file.

The costs are those of static drives on whole scenarios, so the loss is a proxy: the agent
switches vectors within a flight, and a switch has transients a static drive does not.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.context import CHOICES, ContextAgent
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.util.errors import ConfigError
from washout_gym.train.common.run_config import EnvSpec
from washout_gym.train.tuning.static import BANK_ALL

if TYPE_CHECKING:
    from washout_gym.envs.scenarios import ScenarioLibrary

Array = NDArray[np.float64]

_CACHE: dict[tuple[Any, ...], Any] = {}
"""Costs and features already computed in this process (fits of several seeds share them)."""


@dataclass(frozen=True)
class ContextFitConfig:
    """Settings of a fit: ``bank`` (a ``bank.json``), the ``env`` it acts in, the network
    (``hidden`` widths), ``steps`` of Adam at ``learning_rate`` with ``weight_decay``,
    validation every ``eval_every`` steps, ``seed``, and the agent's ``choice``, its
    ``warmup_s`` on the bank's ``all`` vector [s], ``hold_s`` [s] and ``margin``
    (:mod:`washout_gym.agents.context`)."""

    bank: str
    env: str = "pkg:env/spms.yaml"
    hidden: tuple[int, ...] = (64, 64)
    steps: int = 3000
    learning_rate: float = 3e-3
    weight_decay: float = 1e-4
    eval_every: int = 50
    seed: int = 0
    choice: str = "argmax"
    warmup_s: float = 3.0
    hold_s: float = 5.0
    margin: float = 0.2
    max_scenarios: int = 0
    """At most this many scenarios of each split, the first by name (0: all; for tests)."""
    limit_weight: float = 0.0
    """The weight of each vector's limit use in its cost [log-ratio per unit of limit use]
    (:mod:`washout_gym.envs.limits`)."""

    def __post_init__(self) -> None:
        from washout_gym.envs.limits import check_limit_weight

        check_limit_weight(self.limit_weight, "context fit limit_weight")
        if self.choice not in CHOICES:
            raise ConfigError(f"choice {self.choice!r} is not allowed; expected one of "
                              f"{list(CHOICES)}")
        if not self.hidden or any(h < 1 or h > 4096 for h in self.hidden):
            raise ConfigError(f"hidden {list(self.hidden)}: expected 1 to 4096 units per "
                              f"layer, at least one layer")
        for key, lo in (("steps", 1), ("eval_every", 1)):
            if getattr(self, key) < lo:
                raise ConfigError(f"{key} must be >= {lo}, got {getattr(self, key)}")
        if not (self.learning_rate > 0 and math.isfinite(self.learning_rate)):
            raise ConfigError(f"learning_rate must be a positive number, got "
                              f"{self.learning_rate}")


@dataclass
class FitResult:
    """The fitted agent, where it was written, and the scores of the fit."""

    agent: ContextAgent
    path: Path
    train_loss: float
    validation_loss: float
    best_step: int
    validation_headline: float
    seconds: float


def read_bank(path: str | Path, env_cfg: EnvConfig) -> tuple[Array, list[str]]:
    """``(vectors (K, d), labels)`` of a ``bank.json``, checked against the env's action."""
    from washout_gym.envs.config.env import load_env_config

    cfg = load_env_config(env_cfg, action_bank={"file": str(path)})
    assert cfg.bank is not None
    return np.asarray(cfg.bank.vectors, dtype=np.float64), list(cfg.bank.labels)


def static_costs(static_cfg: EnvConfig, names: Sequence[str], vectors: Array,
                 prefix: Array | None = None, after_s: float = 0.0,
                 limit_weight: float = 0.0) -> Array:
    """``(S, K)`` log(e_k / e_ref) of every bank vector as a static drive on every scenario;
    with ``prefix``, each vector switched in after ``after_s`` seconds of it
    (:class:`~washout_gym.train.tuning.static.SwitchInScorer`), the reference too; plus
    ``limit_weight`` times the vector's limit use (the reward's limit-hit term,
    :class:`~washout_gym.envs.limits.LimitPenalty`) when it is not 0."""
    from washout_gym.envs.limits import LimitPenalty, agent_substeps
    from washout_gym.train.common.headline import ERROR_FLOOR
    from washout_gym.train.tuning.static import StaticScorer, SwitchInScorer

    k = vectors.shape[0]
    pairs = [n for n in names for _ in range(k + 1)]
    scorer: Any = StaticScorer(static_cfg, pairs) if prefix is None else \
        SwitchInScorer(static_cfg, pairs, prefix, [after_s])
    acts = np.concatenate([vectors, np.zeros((1, vectors.shape[1]))])
    stats = scorer(np.tile(acts, (len(names), 1)))
    e = np.maximum(stats["perceived_error_rms"].reshape(len(names), k + 1), ERROR_FLOOR)
    cost = np.log(e[:, :k]) - np.log(e[:, k:])
    if limit_weight > 0:
        pen = LimitPenalty.of(static_cfg.reward, limit_weight)
        sub = int(getattr(scorer, "agent_substeps", agent_substeps(static_cfg)))
        cost = cost + pen.cost_of(stats, sub).reshape(len(names), k + 1)[:, :k]
    return np.asarray(cost)


def decision_features(env_cfg: EnvConfig, names: Sequence[str], first: int = 0
                      ) -> list[Array]:
    """Per scenario, ``(H - first, F)`` the cue features at each of its decisions from the
    ``first`` on, as the env's
    observation shows them (float32, divided by the block's scale, clipped) and multiplied
    back by the scale, i.e. what :meth:`ContextAgent.probabilities` computes from."""
    from washout_gym.envs.cue_features import features_of
    from washout_gym.envs.episodes import EpisodeBatch
    from washout_gym.envs.observation import FEATURE_SCALE, OBS_BOUND

    batch = EpisodeBatch(env_cfg, 1)
    batch.bank.ensure(list(names))
    sub = env_cfg.substeps
    out = []
    for n in names:
        i = batch.bank.index[n]
        o, length = int(batch.bank.offsets[i]), int(batch.bank.lengths[i])
        x = batch.bank.data[o:o + length, :6].copy()
        x[:, 2] += env_cfg.sim.g
        f = features_of(x, env_cfg.sim.dt, batch.core.thresholds)
        steps = length // sub
        if env_cfg.max_episode_steps:
            steps = min(steps, env_cfg.max_episode_steps)
        # the observation before decision j shows the features after j * sub sim steps
        rows = np.array([0] + [j * sub - 1 for j in range(1, steps)], dtype=np.intp)
        rows = rows[min(first, len(rows) - 1):]
        shown = np.clip(f[rows] / FEATURE_SCALE, -OBS_BOUND, OBS_BOUND).astype(np.float32)
        out.append(shown.astype(np.float64) * FEATURE_SCALE)
    return out


def family_weights(families: Sequence[str]) -> Array:
    """Per scenario, 1 / (number of families x scenarios of its family): families weigh the
    same and the weights sum to 1."""
    fams = list(families)
    count = {f: fams.count(f) for f in set(fams)}
    return np.array([1.0 / (len(count) * count[f]) for f in fams])


class _Data:
    """The stacked decisions of a set of scenarios: features, their scenario's costs and each
    decision's weight (its scenario's family weight spread over its decisions)."""

    def __init__(self, feats: list[Array], costs: Array, families: Sequence[str]) -> None:
        import torch

        w = family_weights(families)
        self.x = torch.as_tensor(np.concatenate(feats), dtype=torch.float32)
        self.c = torch.as_tensor(np.concatenate([np.repeat(costs[s:s + 1], len(f), axis=0)
                                                 for s, f in enumerate(feats)]),
                                 dtype=torch.float32)
        self.w = torch.as_tensor(np.concatenate([np.full(len(f), w[s] / len(f))
                                                 for s, f in enumerate(feats)]),
                                 dtype=torch.float32)

    def loss(self, net: Any) -> Any:
        import torch

        p = torch.softmax(net(self.x), dim=1)
        return ((p * self.c).sum(dim=1) * self.w).sum()


class FitInputs(NamedTuple):
    """What a context fit reads (:func:`read_fit_inputs`)."""

    spec: EnvSpec
    env_cfg: EnvConfig
    vectors: Array
    labels: list[str]
    lib: ScenarioLibrary
    train_names: list[str]
    val_names: list[str]


def read_fit_inputs(cfg: ContextFitConfig) -> FitInputs:
    """The inputs of a fit of ``cfg``, read and checked as the fit needs them, before any of
    its work: the env (dynamic, one action entry per parameter), the bank (over the env's
    action, :func:`read_bank`), the training and validation scenarios of its library (the
    first ``max_scenarios``); a :class:`ConfigError` naming the input otherwise."""
    from washout_gym.envs.scenarios import ScenarioLibrary

    spec = EnvSpec(cfg.env, {})
    env_cfg = spec.build()
    if env_cfg.static or env_cfg.bank is not None:
        raise ConfigError(f"env {cfg.env!r}: a context agent acts in a dynamic env with one "
                          f"action entry per parameter (no static variant, no action bank)")
    vectors, labels = read_bank(cfg.bank, env_cfg)
    lib = ScenarioLibrary.from_config(env_cfg.scenario_config)
    train_names, val_names = list(lib.names("train")), list(lib.names("validation"))
    if cfg.max_scenarios:
        train_names, val_names = train_names[:cfg.max_scenarios], val_names[:cfg.max_scenarios]
    if not train_names or not val_names:
        raise ConfigError(f"{env_cfg.scenario_config}: a context fit needs training and "
                          f"validation scenarios")
    return FitInputs(spec, env_cfg, vectors, labels, lib, train_names, val_names)


def fit_context(cfg: ContextFitConfig, output: str | Path, progress: bool = True
                ) -> FitResult:
    """Fit a context agent (module docstring) and write it to ``output`` (a JSON file)."""
    import torch

    from washout_gym.agents.reference import ReferenceAgent
    from washout_gym.envs.util.progress import Progress
    from washout_gym.train.common.headline import macro_log_ratio
    from washout_gym.train.evaluation.evaluation import run_episodes

    t0 = time.perf_counter()
    spec, env_cfg, vectors, labels, lib, train_names, val_names = read_fit_inputs(cfg)
    fam = {n: lib.entry(n).family for n in train_names + val_names}
    static_cfg = spec.build(static=True)
    default = labels.index(BANK_ALL) if BANK_ALL in labels else None
    warmup = int(round(cfg.warmup_s / env_cfg.decision_interval)) if default is not None else 0
    hold = max(int(round(cfg.hold_s / env_cfg.decision_interval)), 1)
    bar = Progress(4, "fit-context", "stages", enabled=progress)
    prefix = None if default is None or warmup == 0 else vectors[default]
    data = {}
    for s, names in (("train", train_names), ("validation", val_names)):
        key = (str(cfg.bank), cfg.env, tuple(names), cfg.warmup_s, vectors.tobytes(),
               cfg.limit_weight)
        if key not in _CACHE:
            _CACHE[key] = (static_costs(static_cfg, names, vectors, prefix, cfg.warmup_s,
                                        cfg.limit_weight),
                           decision_features(env_cfg, names, warmup))
        costs, feats = _CACHE[key]
        data[s] = _Data(feats, costs, [fam[n] for n in names])
    bar.update(1)
    bar.update(1)

    torch.manual_seed(cfg.seed)
    mods: list[Any] = []
    width = data["train"].x.shape[1]                 # the features, N_FEATURES
    for h in cfg.hidden:
        mods += [torch.nn.Linear(width, h), torch.nn.Tanh()]
        width = h
    mods.append(torch.nn.Linear(width, vectors.shape[0]))
    net = torch.nn.Sequential(*mods)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.learning_rate,
                           weight_decay=cfg.weight_decay)
    best = (math.inf, -1, [p.detach().clone() for p in net.parameters()])
    train_loss = math.nan
    for step in range(cfg.steps + 1):
        if step % cfg.eval_every == 0 or step == cfg.steps:
            with torch.no_grad():
                v = float(data["validation"].loss(net))
            if v < best[0]:
                best = (v, step, [p.detach().clone() for p in net.parameters()])
        if step == cfg.steps:
            break
        opt.zero_grad()
        loss = data["train"].loss(net)
        loss.backward()
        opt.step()
    with torch.no_grad():
        for p, q in zip(net.parameters(), best[2]):
            p.copy_(q)
        train_loss = float(data["train"].loss(net))
    bar.update(1)
    linear = [m for m in net if isinstance(m, torch.nn.Linear)]
    layers = [(m.weight.detach().double().numpy(), m.bias.detach().double().numpy())
              for m in linear]
    names_a = tuple(p.name for p in env_cfg.action)
    agent = ContextAgent(vectors, labels, layers, names_a, choice=cfg.choice, name="context",
                         env_spec=spec.to_dict(),
                         default=None if default is None else labels[default],
                         warmup_steps=warmup, hold_steps=hold, margin=cfg.margin)
    # the validation headline as the agent really acts: in the env, choosing along the flight
    val_cfg = spec.build(scenarios={"names": val_names})
    fams = {n: fam[n] for n in val_names}
    rows = run_episodes(agent, val_cfg, val_names, families=fams)
    ref = run_episodes(ReferenceAgent(), val_cfg, val_names, families=fams)
    e = np.array([r["perceived_error_rms"] for r in rows])
    er = np.array([r["perceived_error_rms"] for r in ref])
    val_h = float(math.expm1(float(macro_log_ratio(e, er, [fams[n] for n in val_names]))))
    bar.update(1)
    bar.close()
    seconds = time.perf_counter() - t0
    method = "expected hindsight cost of the chosen bank vector (train/learning/context.py)"
    agent.fit = {"method": method,
                 "settings": {**asdict(cfg), "hidden": list(cfg.hidden)},
                 "bank": str(cfg.bank), "train_scenarios": len(train_names),
                 "validation_scenarios": len(val_names), "train_loss": train_loss,
                 "validation_loss": best[0], "best_step": best[1],
                 "validation_headline": val_h, "seconds": seconds}
    path = agent.save(output)
    return FitResult(agent, Path(path), train_loss, best[0], best[1], val_h, seconds)
