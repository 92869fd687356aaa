"""The environment's configuration (SPEC section 8), as validated data.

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

from washout_gym.envs.action import ActionParameter
from washout_gym.envs.config.paths import canonical_path, resolve_path
from washout_gym.envs.config.reader import Reader, load_yaml
from washout_gym.envs.config.sim import SimConfig, read_sim_config
from washout_gym.envs.config.washout import (
    PARAM_BOUNDS,
    PARAM_INDEX,
    PARAM_NAMES,
    WashoutParams,
    load_washout,
)
from washout_gym.envs.errors import ConfigError, UnknownOverrideError

SCENARIO_SPLITS: tuple[str, ...] = ("train", "validation", "heldout")
"""The splits a scenario belongs to (``validation``: seeds of training families kept for model
selection; ``heldout``: for the final evaluation only)."""

SPLITS: tuple[str, ...] = (*SCENARIO_SPLITS, "all")
"""The splits a scenario pool may be drawn from (``all``: every scenario)."""

TERMINATION_EVENTS = ("stroke_violation", "guard_activation")


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward terms (see :mod:`washout_gym.envs.reward`)."""

    perceived_error: float
    channel_weights: tuple[float, ...]
    envelope_hit: float
    guard_activation: float
    stroke_violation: float
    action_change: float


@dataclass(frozen=True)
class EnvConfig:
    """Everything an environment needs, SI.

    decision_interval: agent step [s] (a whole number of sim steps). static: one action per
    episode. scenario_config / split / scenario_names: where episodes come from.
    terminate_on: events that end an episode. max_episode_steps: internal horizon cap in agent
    steps (0 = the scenario's end).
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
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)
    """The data the config was read from (file plus overrides, paths canonical), so that
    further overrides apply to it (:func:`load_env_config`). Not part of equality."""

    @property
    def substeps(self) -> int:
        """Sim steps per agent step."""
        return int(round(self.decision_interval / self.sim.dt))

    def reference_vector(self) -> np.ndarray:
        """``(P,)`` the reference washout parameters (:data:`PARAM_NAMES` order, SI)."""
        return self.reference.vector()

    def action_to_params(self, actions: np.ndarray) -> np.ndarray:
        """``(B, d)`` actions in [-1, 1] -> ``(B, P)`` full parameter vectors
        (:meth:`washout_gym.envs.action.ActionMap.to_params`)."""
        from washout_gym.envs.action import ActionMap

        return ActionMap(self.action, self.reference).to_params(actions)


OVERRIDE_KEYS = ("sim", "reference", "decision_interval", "static", "scenarios", "action",
                 "reward", "terminate_on", "max_episode_steps", "name", "description")
"""Keys a constructor override may set (the top-level keys of an env config file)."""

MERGED_KEYS = ("sim", "reward", "scenarios")
"""Override keys whose mappings merge one level deep into the config's (the others replace)."""

PATH_KEYS: tuple[tuple[str, ...], ...] = (("reference",), ("sim", "spms"), ("sim", "fsaa"),
                                          ("sim", "perception"), ("scenarios", "config"))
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
    reference = load_washout(r.path("reference"))
    decision = r.float("decision_interval", sim.dt, 100.0)
    n_sub = decision / sim.dt
    if abs(n_sub - round(n_sub)) > 1e-6:
        raise r.error("decision_interval", decision,
                      f"a whole multiple of sim.dt = {sim.dt:g} s")
    static = r.bool("static")
    sc = r.sub("scenarios")
    scenario_config = sc.path("config", default="pkg:scenarios.yaml")
    split = sc.choice("split", SPLITS, default="train")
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
        low = pr.float("low", blo, bhi)
        high = pr.float("high", blo, bhi)
        log = pr.bool("log", default=False)
        pr.finish()
        ref = reference[pname]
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
    rw = r.sub("reward")
    reward = RewardWeights(
        perceived_error=rw.float("perceived_error", 0.0),
        channel_weights=rw.vector("channel_weights", 6, 0.0),
        envelope_hit=rw.float("envelope_hit", 0.0),
        guard_activation=rw.float("guard_activation", 0.0),
        stroke_violation=rw.float("stroke_violation", 0.0),
        action_change=rw.float("action_change", 0.0),
    )
    rw.finish()
    term = r.raw("terminate_on", default=["stroke_violation"])
    if not isinstance(term, (list, tuple)) or any(t not in TERMINATION_EVENTS for t in term):
        raise r.error("terminate_on", term, f"a list drawn from {list(TERMINATION_EVENTS)}")
    max_steps = r.int("max_episode_steps", 0, default=0)
    r.finish()
    return EnvConfig(name, src, sim, reference, decision, static, scenario_config, split,
                     tuple(names), tuple(params), reward, tuple(term), max_steps, raw)
