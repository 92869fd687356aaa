"""The environment's configuration (docs/physics.md §8), as validated data.

An environment config is a YAML file (``configs/env/*.yaml``) plus keyword overrides given to
the constructor; both go through the same strict :class:`~washout_gym.envs.config.Reader`, so a
misspelt key or an out-of-range value is an error naming the key and what is allowed.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.envs.config.action import ActionParameter
from washout_gym.envs.config.motion_command import MotionCommand, read_motion_command
from washout_gym.envs.config.observation import BLOCK_NAMES
from washout_gym.envs.config.paths import canonical_path, resolve_path
from washout_gym.envs.config.reader import Reader, load_yaml
from washout_gym.envs.config.sim import SimConfig, read_sim_config
from washout_gym.envs.config.washout import (
    PARAM_BOUNDS,
    PARAM_INDEX,
    PARAM_NAMES,
    WashoutParams,
    load_reference,
)
from washout_gym.envs.limits import LIMIT_WEIGHT_MAX
from washout_gym.envs.util.errors import ConfigError, UnknownOverrideError

SAMPLING: tuple[str, ...] = ("uniform", "family")
"""How an env draws the scenario of a new episode from its pool: uniformly, or a family
uniformly and then one of its scenarios (every family weighs the same)."""

SCENARIO_SPLITS: tuple[str, ...] = ("train", "validation", "heldout")
"""The splits a scenario belongs to (``validation``: seeds of training families kept for model
selection; ``heldout``: for the final evaluation only)."""

FAMILY_SPLITS: tuple[str, ...] = ("train", "heldout")
"""The split a whole family is in: ``train`` (its seeds then go to the scenario splits of
:data:`SCENARIO_SPLITS` as its ``seeds`` say) or ``heldout`` (every scenario held out)."""

SPLITS: tuple[str, ...] = (*SCENARIO_SPLITS, "all")
"""The splits a scenario pool may be drawn from (``all``: every scenario)."""

TERMINATION_EVENTS = ("stroke_violation", "guard_activation")

REWARD_MODES: tuple[str, ...] = ("error", "shadow_log_ratio", "shadow_relative")
"""The reward's error-term modes (:mod:`washout_gym.envs.reward`)."""


MAX_REWARD_WEIGHT = 1e6
"""Largest reward weight (each term's and each channel's) [-]: far above any useful weighting
(the shipped ones are 0.01 .. 20), far below where a weight times the largest errors, limit
counts and episode lengths the physics can give would overflow, so the reward and an
episode's return stay finite. Reward weights of 1e308 gave NaN returns."""


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward terms (see :mod:`washout_gym.envs.reward`)."""

    perceived_error: float
    channel_weights: tuple[float, ...]
    envelope_hit: float
    guard_activation: float
    stroke_violation: float
    action_change: float
    mode: str = "error"
    """The error term (:data:`REWARD_MODES`)."""
    epsilon: float = 0.01
    """The shadow modes' eps, in the unit of MS: mean squared threshold-normalised error [-]."""
    shadow: WashoutParams | None = None
    """The shadow drive's parameters (the ``shadow_*`` modes); None: the env's reference."""
    limit_weight: float = 1.0
    """Multiplies the three limit-hit terms (envelope hit, guard activation, stroke
    violation): the reward's limit-use penalty weight, in reward units per unit of limit use
    (:mod:`washout_gym.envs.limits`); 1 keeps the weights as given."""


@dataclass(frozen=True)
class ActionBank:
    """A bank of K static parameter vectors the agent chooses or blends among
    (``action_bank`` of an env config; written by ``washout-gym tune --bank``).

    vectors: ``(K, d)`` each vector in the normalised coordinates of the env's ``action``
    mapping (its parameters, in order); labels: the context each was tuned for; temperature:
    the softmax's sharpness (the agent's action a in [-1, 1]^K gives the weights
    softmax(temperature a)); source: the bank file.
    """

    vectors: tuple[tuple[float, ...], ...]
    labels: tuple[str, ...]
    temperature: float
    source: str
    default: int | None = None
    """The index of the vector ``a = 0`` stands for (``action_bank.default``, a label; None:
    ``a = 0`` is the bank's mean)."""


@dataclass(frozen=True)
class EnvConfig:
    """Everything an environment needs, SI.

    decision_interval: agent step [s] (a whole number of sim steps). static: one action per
    episode. scenario_config / split / scenario_names: where episodes come from.
    terminate_on: events that end an episode. max_episode_steps: internal horizon cap in agent
    steps (0 = the scenario's end). observation: the observation's blocks. bank: the
    action bank, if the agent chooses among static vectors.
    """

    name: str
    source: str
    sim: SimConfig
    reference: WashoutParams
    decision_interval: float
    static: bool
    scenario_config: str
    split: str
    scenario_names: tuple[str, ...]
    action: tuple[ActionParameter, ...]
    reward: RewardWeights
    terminate_on: tuple[str, ...]
    max_episode_steps: int
    observation: tuple[str, ...] | None = None
    """The observation blocks (:data:`~washout_gym.envs.config.observation.BLOCK_NAMES`; None:
    all)."""
    bank: ActionBank | None = None
    """The action bank (None: the action is residual around the reference, one entry per
    exposed parameter)."""
    sampling: str = "uniform"
    """How a new episode's scenario is drawn from the pool (:data:`SAMPLING`)."""
    motion: MotionCommand = MotionCommand()
    """The motion-command action mode (``motion_command:``; docs/physics.md §8.8): none, a
    residual tilt (and translation) added to the washout's command, or a direct command."""
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)
    """The data the config was read from (file plus overrides, paths canonical), so that
    further overrides apply to it (:func:`load_env_config`). Not part of equality."""

    @property
    def parameter_size(self) -> int:
        """The action's parameter part: one weight per bank vector with an action bank, else
        one entry per exposed parameter; 0 when a motion-command mode leaves it out."""
        if not self.motion.parameters:
            return 0
        return len(self.bank.vectors) if self.bank is not None else len(self.action)

    @property
    def action_size(self) -> int:
        """The agent's action size: the parameter part (:attr:`parameter_size`), then the
        motion-command part (:attr:`MotionCommand.size`)."""
        return self.parameter_size + self.motion.size

    @property
    def substeps(self) -> int:
        """Sim steps per agent step."""
        return int(round(self.decision_interval / self.sim.dt))

    def reference_vector(self) -> np.ndarray:
        """``(P,)`` the reference washout parameters (:data:`PARAM_NAMES` order, SI)."""
        return self.reference.vector()


OVERRIDE_KEYS = ("sim", "reference", "decision_interval", "static", "scenarios", "action",
                 "reward", "terminate_on", "max_episode_steps", "name", "description",
                 "observation", "action_bank", "motion_command")
"""Keys a constructor override may set (the top-level keys of an env config file)."""

MERGED_KEYS = ("sim", "reward", "scenarios", "action_bank", "motion_command")
"""Override keys whose mappings merge one level deep into the config's (the others replace)."""

PATH_KEYS: tuple[tuple[str, ...], ...] = (("reference",), ("sim", "spms"), ("sim", "fsaa"),
                                          ("sim", "perception"), ("scenarios", "config"),
                                          ("reward", "shadow_params"), ("action_bank", "file"))
"""Keys of an env config (and of its overrides) that name files to read."""


def merge_overrides(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` applied: a mapping under a :data:`MERGED_KEYS` key merges
    one level deep, anything else replaces. The one merge of env overrides."""
    out = copy.deepcopy(dict(base))
    for k, v in overrides.items():
        if k in MERGED_KEYS and isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = {**out[k], **copy.deepcopy(dict(v))}
        else:
            out[k] = copy.deepcopy(v)
    return out


def map_paths(data: Mapping[str, Any], fn: Callable[[str, str], str]) -> dict[str, Any]:
    """A copy of env config data (or overrides) with ``fn(dotted_key, value)`` applied to every
    string under a :data:`PATH_KEYS` key (other values, also malformed ones, are left for the
    reader to report)."""
    out = copy.deepcopy(dict(data))
    for keys in PATH_KEYS:
        holder: Any = out
        for k in keys[:-1]:
            holder = holder.get(k) if isinstance(holder, dict) else None
        if isinstance(holder, dict) and isinstance(holder.get(keys[-1]), str):
            holder[keys[-1]] = fn(".".join(keys), holder[keys[-1]])
    return out


def canonical_paths(data: Mapping[str, Any], base: Path | None, source: str) -> dict[str, Any]:
    """``data`` with every path resolved against ``base`` (None: the working directory) and
    written canonically (``pkg:NAME`` or absolute), so it reads the same from anywhere."""
    def fn(key: str, value: str) -> str:
        return canonical_path(resolve_path(value, base, where=f"{source}: key '{key}'"))
    return map_paths(data, fn)


def _check_override_keys(overrides: Mapping[str, Any]) -> None:
    for k in overrides:
        if k not in OVERRIDE_KEYS:
            raise UnknownOverrideError(
                f"unknown environment override {k!r} (got an unexpected keyword argument "
                f"{k!r}); allowed: {sorted(OVERRIDE_KEYS)} (and render_mode)")


def load_env_config(config: str | Path | dict[str, Any] | EnvConfig | None = None,
                    **overrides: Any) -> EnvConfig:
    """Read an env config (a path or a shipped name like ``env/spms.yaml``, a mapping, an
    :class:`EnvConfig`, or None for the default ``pkg:env/spms.yaml``) and apply
    ``overrides`` (paths in them are relative to the working directory; paths in a mapping
    too)."""
    _check_override_keys(overrides)
    if isinstance(config, EnvConfig):
        if not overrides:
            return config
        data, src = dict(config.raw), config.source
    elif isinstance(config, dict):
        data, src = canonical_paths(config, None, "<env config mapping>"), "<env config mapping>"
    else:
        path = "pkg:env/spms.yaml" if config is None else config
        raw_data, src = load_yaml(path)
        data = canonical_paths(raw_data, resolve_path(src).parent, src)
    if overrides:
        data = merge_overrides(data, canonical_paths(overrides, None, "override"))
        src = f"{src[:-1]}, then {sorted(overrides)})" if src.endswith(")") and \
            " (with overrides " in src else f"{src} (with overrides {sorted(overrides)})"
    return read_env_config(data, src)


def read_env_config(data: dict[str, Any], src: str) -> EnvConfig:
    """An :class:`EnvConfig` from data whose paths are canonical (:func:`canonical_paths`)."""
    raw = copy.deepcopy(data)
    r = Reader(data, src, base=None)
    name = r.str("name")
    r.str("description", default="")
    sim = read_sim_config(r.sub("sim"))
    reference = load_reference(r.path("reference"))
    decision = r.float("decision_interval", sim.dt, 100.0)
    n_sub = decision / sim.dt
    if abs(n_sub - round(n_sub)) > 1e-6:
        raise r.error("decision_interval", decision,
                      f"a whole multiple of sim.dt = {sim.dt:g} s")
    static = r.bool("static")
    sc = r.sub("scenarios")
    scenario_config = sc.path("config", default="pkg:scenarios.yaml")
    split = sc.choice("split", SPLITS, default="train")
    sampling = sc.choice("sampling", SAMPLING, default="uniform")
    names = sc.raw("names", default=[])
    if not isinstance(names, (list, tuple)) or not all(isinstance(n, str) for n in names):
        raise sc.error("names", names, "a list of scenario names")
    sc.finish()
    ar = r.sub("action")
    params = []
    for pname in ar.keys():
        if pname not in PARAM_INDEX:
            raise ar.error(pname, pname, f"a washout parameter name, one of {list(PARAM_NAMES)}")
        pr = ar.sub(pname)
        blo, bhi = PARAM_BOUNDS[pname]
        ref = reference[pname]
        log = pr.bool("log", default=False)
        if pr.has("span"):
            low, high = _span_range(pr, pname, ref, log)
        else:
            low = pr.float("low", blo, bhi)
            high = pr.float("high", blo, bhi)
        pr.finish()
        if not low <= ref <= high:
            raise ConfigError(f"{src}: key 'action.{pname}': range [{low:g}, {high:g}] must "
                              f"contain the reference value {ref:g} of {reference.name!r}")
        if low == high:
            raise ConfigError(f"{src}: key 'action.{pname}': low must be below high")
        if log and low <= 0.0:
            raise ConfigError(f"{src}: key 'action.{pname}.low': value {low!r} must be > 0 "
                              f"on a log scale")
        params.append(ActionParameter(pname, low, high, log, ref))
    ar.finish()
    if not params:
        raise ConfigError(f"{src}: key 'action': expose at least one washout parameter")
    reward = _read_reward(r.sub("reward"))
    observation = _read_observation(r)
    bank_data = r.raw("action_bank", default=None)
    bank = None if bank_data is None else _read_bank(
        Reader(bank_data, r.source, "action_bank.", r.base), params)
    term = r.raw("terminate_on", default=["stroke_violation"])
    if not isinstance(term, (list, tuple)) or any(t not in TERMINATION_EVENTS for t in term):
        raise r.error("terminate_on", term, f"a list drawn from {list(TERMINATION_EVENTS)}")
    max_steps = r.int("max_episode_steps", 0, default=0)
    motion = read_motion_command(r.sub("motion_command"), sim) if r.has("motion_command") \
        else MotionCommand()
    r.finish()
    return EnvConfig(name, src, sim, reference, decision, static, scenario_config, split,
                     tuple(names), tuple(params), reward, tuple(term), max_steps,
                     observation, bank, sampling, motion, raw)


def _span_range(pr: Reader, pname: str, ref: float, log: bool) -> tuple[float, float]:
    """``action.<pname>.span`` (instead of ``low`` / ``high``): a range centred on the
    reference value ``ref`` (the env's ``reference``, e.g. a tuned vector): ``[ref - span,
    ref + span]`` in the parameter's unit, or with ``log: true`` the factor ``[ref / span,
    ref * span]`` (span > 1); either cut to the parameter's admissible range
    (:data:`PARAM_BOUNDS`). So the map of a learner centred on a tuned vector is not pinned
    at a bound where the tuned value sits near the end of a fixed range."""
    blo, bhi = PARAM_BOUNDS[pname]
    if pr.has("low") or pr.has("high"):
        raise pr.error("span", pr.raw("span"), "either span or low/high, not both")
    if log:
        f = pr.float("span", 1.0, 1e3, lo_open=True)
        low, high = max(ref / f, blo), min(ref * f, bhi)
        if low <= 0.0:
            raise pr.error("span", f, f"a factor that keeps the range above 0 on a log scale "
                                      f"(reference {ref:g})")
    else:
        w = pr.float("span", 0.0, bhi - blo, lo_open=True)
        low, high = max(ref - w, blo), min(ref + w, bhi)
    return low, high


def _read_reward(rw: Reader) -> RewardWeights:
    """The ``reward:`` mapping."""
    mode = rw.choice("mode", REWARD_MODES, default="error")
    shadow = load_reference(rw.path("shadow_params")) if rw.has("shadow_params") else None
    top = MAX_REWARD_WEIGHT
    reward = RewardWeights(
        perceived_error=rw.float("perceived_error", 0.0, top),
        channel_weights=rw.vector("channel_weights", 6, 0.0, top),
        envelope_hit=rw.float("envelope_hit", 0.0, top),
        guard_activation=rw.float("guard_activation", 0.0, top),
        stroke_violation=rw.float("stroke_violation", 0.0, top),
        action_change=rw.float("action_change", 0.0, top),
        mode=mode,
        epsilon=rw.float("epsilon", 0.0, 1e3, lo_open=True, default=0.01),
        shadow=shadow,
        limit_weight=rw.float("limit_weight", 0.0, LIMIT_WEIGHT_MAX, default=1.0),
    )
    rw.finish()
    return reward


def _read_observation(r: Reader) -> tuple[str, ...] | None:
    """The ``observation:`` mapping (``blocks``: a list of block names; absent: all)."""
    if not r.has("observation"):
        return None
    o = r.sub("observation")
    blocks = o.raw("blocks")
    if not isinstance(blocks, list) or not blocks or \
            any(not isinstance(b, str) or b not in BLOCK_NAMES for b in blocks) or \
            len(set(blocks)) != len(blocks):
        raise o.error("blocks", blocks, f"a non-empty list of distinct block names from "
                                        f"{list(BLOCK_NAMES)}")
    o.finish()
    return tuple(blocks)


def _read_bank(r: Reader, params: list[ActionParameter]) -> ActionBank:
    """The ``action_bank:`` mapping (read by ``r``): ``file`` (a bank.json of
    ``washout-gym tune --bank``) and ``temperature``; its vectors must be over the env's
    exposed parameters, in order."""
    from washout_gym.envs.util.reading import read_json, real_array
    from washout_gym.envs.util.text import quote

    b = r
    path = b.path("file", what="action bank file")
    temperature = b.float("temperature", 0.0, 100.0, lo_open=True, default=4.0)
    default = b.str("default", default=None)
    b.finish()
    data = read_json(resolve_path(path), "action bank file", ConfigError)
    names = [p.name for p in params]
    where = f"{r.source}: key 'action_bank.file' ({path})"
    if not isinstance(data, dict) or data.get("kind") != "bank" or \
            not isinstance(data.get("vectors"), list) or not data["vectors"]:
        raise ConfigError(f"{where}: not a bank file (expected 'kind': 'bank' and a non-empty "
                          f"'vectors' list, as `washout-gym tune --bank` writes)")
    if list(data.get("action_names") or []) != names:
        raise ConfigError(f"{where}: its vectors are over {data.get('action_names')}, the env "
                          f"exposes {names}; allowed: a bank tuned on this action mapping")
    vectors, labels = [], []
    for i, v in enumerate(data["vectors"]):
        if not isinstance(v, dict):
            raise ConfigError(f"{where}: vector {i} must be a mapping {{label, action, ...}}")
        a = real_array(v.get("action"), f"{where}: vector {i} 'action'", ConfigError)
        if a.shape != (len(names),) or (np.abs(a) > 1).any():
            raise ConfigError(f"{where}: vector {i} must have {len(names)} finite entries in "
                              f"[-1, 1]")
        label = v.get("label", f"v{i}")
        if not isinstance(label, str):
            raise ConfigError(f"{where}: vector {i} 'label' must be a string, got "
                              f"{quote(label)}")
        vectors.append(tuple(float(x) for x in a))
        labels.append(label)
    if default is not None and default not in labels:
        raise ConfigError(f"{r.source}: key 'action_bank.default': value {default!r} is not "
                          f"allowed; expected one of the bank's labels {labels}")
    return ActionBank(tuple(vectors), tuple(labels), temperature, path,
                      None if default is None else labels.index(default))
