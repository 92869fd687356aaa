"""Shared pieces of the tune / train / evaluate configs: the env block and split checks.

An ``env`` block names an env config and constructor overrides::

    env:
      config: env/spms.yaml     # a shipped name (pkg:env/spms.yaml) or a path
      overrides: {}             # top-level env keys (sim, reward, action, scenarios, ...)

Paths in it (``config``, and the file-valued overrides such as ``reference``) are relative to
the file the block is written in (:mod:`washout_gym.envs.config.paths`). It is read strictly and
validated by building the :class:`EnvConfig` once, so a mistake shows when the config is
loaded, not halfway through a run.

Held-out protection: :func:`check_not_heldout` refuses an env whose scenario pool touches the
held-out split; it runs when a tune or train config is read and again when a run starts.
"""

from __future__ import annotations

import copy
import json
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from washout_gym.envs.config import Reader
from washout_gym.envs.config.env import (
    SCENARIO_SPLITS,
    EnvConfig,
    canonical_paths,
    load_env_config,
    map_paths,
    merge_overrides,
)
from washout_gym.envs.config.paths import PKG, portable_path, resolve_path
from washout_gym.envs.util.errors import ConfigError

TRAINING_SPLITS = ("train", "validation")
"""Splits a tuner or a learner may look at. ``heldout`` is for the final evaluation only."""

SEED_MAX = 2**31 - 1
"""The largest seed a config's ``seed`` key takes (and :func:`check_seeds` allows)."""

assert set(TRAINING_SPLITS) < set(SCENARIO_SPLITS)


@dataclass(frozen=True)
class EnvSpec:
    """An env config name/path plus constructor overrides (JSON/YAML-able). Paths are as
    the working directory sees them (:func:`read_env_spec` writes them canonically:
    ``pkg:NAME`` or absolute)."""

    config: str = "pkg:env/spms.yaml"
    overrides: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # built configs by their extra overrides: not a field (not compared, not serialised)
        object.__setattr__(self, "_built", {})

    def build(self, **more: Any) -> EnvConfig:
        """The EnvConfig with ``overrides`` and then ``more`` applied (mappings under
        ``sim``, ``reward`` and ``scenarios`` merge one level deep). Built once per distinct
        ``more`` (the YAML files are read once)."""
        key = json.dumps(more, sort_keys=True, default=str)
        built: dict[str, EnvConfig] = self._built  # type: ignore[attr-defined]
        cfg = built.get(key)
        if cfg is None:
            cfg = load_env_config(self.config, **merge_overrides(self.overrides, more))
            built[key] = cfg
        return cfg

    def to_dict(self, relative_to: Path | None = None) -> dict[str, Any]:
        """``{"config", "overrides"}``; with ``relative_to`` (the folder of the file it is
        written into), every path as that file should name it (``pkg:NAME`` or relative)."""
        if relative_to is None:
            return {"config": self.config, "overrides": copy.deepcopy(self.overrides)}

        def rel(_key: str, value: str) -> str:
            return portable_path(resolve_path(value), relative_to)

        return {"config": rel("config", self.config),
                "overrides": map_paths(self.overrides, rel)}

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> EnvSpec:
        """The spec of a :meth:`to_dict` mapping (missing keys: the shipped SPMS env, no
        overrides); None or empty gives the default spec."""
        if not data:
            return cls()
        return cls(str(data.get("config", "pkg:env/spms.yaml")),
                   dict(data.get("overrides") or {}))


def read_env_spec(r: Reader, default_config: str, tuned_reference: str | None = None
                  ) -> EnvSpec:
    """Read an ``env`` block (see the module docstring) and check it builds and stays off the
    held-out split. ``default_config`` is a shipped name. A block with
    ``reference_from_tuning: true`` acts around a tuned parameter set: ``tuned_reference`` (a
    washout parameter file, relative to the working directory; ``washout-gym experiment``
    passes its tuner's ``washout.yaml``) becomes its ``reference``, else the block's own
    ``overrides.reference`` is required."""
    default = default_config if default_config.startswith(PKG) else PKG + default_config
    config = r.path("config", default=default, what="env config")
    overrides = r.raw("overrides", default={}) or {}
    if not isinstance(overrides, dict):
        raise r.error("overrides", overrides, "a mapping of env config keys to values")
    from_tuning = r.bool("reference_from_tuning", default=False)
    r.finish()
    if isinstance(overrides.get("reference"), str):  # a tuned set made by another command
        from washout_gym.train.common.prerequisites import require_reference

        require_reference(overrides["reference"], f"{r.source}: key '{r.prefix}overrides."
                                                  f"reference'", r.base)
    overrides = canonical_paths(overrides, r.base, f"{r.source}: key '{r.prefix}overrides'")
    if from_tuning and tuned_reference is not None and "reference" not in overrides:
        overrides = merge_overrides(overrides, canonical_paths(
            {"reference": tuned_reference}, None, "the tuned reference"))
    elif from_tuning and "reference" not in overrides:
        raise ConfigError(f"{r.source}: key '{r.prefix}reference_from_tuning': this config "
                          f"acts around a tuned parameter set, but none was given; run it "
                          f"through `washout-gym experiment` (which supplies its tuner's "
                          f"washout.yaml), give one with `washout-gym train --reference PATH` "
                          f"(a tuner's washout.yaml, best.json or folder; `washout-gym tune "
                          f"--config tune/spms.yaml` makes one), or set "
                          f"'{r.prefix}overrides.reference' to a washout parameter file")
    spec = EnvSpec(config, overrides)
    cfg = spec.build()
    check_not_heldout(cfg, f"{r.source}: key '{r.prefix.rstrip('.')}'")
    return spec


def with_reference(data: dict[str, Any], reference: str | None) -> dict[str, Any]:
    """A config mapping (a train or policy config as read) whose ``env.overrides.reference``
    is ``reference`` (a washout parameter file or static agent file the action map is centred
    on, absolute or relative to the working directory); ``data`` unchanged when None."""
    if reference is None:
        return data
    env_data = dict(data.get("env") or {})
    env_data["overrides"] = {**dict(env_data.get("overrides") or {}), "reference": reference}
    return {**data, "env": env_data}


def check_not_heldout(cfg: EnvConfig, where: str) -> None:
    """Refuse an env config that would train or tune on held-out scenarios."""
    if cfg.split not in TRAINING_SPLITS and not cfg.scenario_names:
        raise ConfigError(f"{where}: scenarios.split {cfg.split!r} is not allowed for tuning "
                          f"or training; allowed: {list(TRAINING_SPLITS)} (held-out scenarios "
                          f"are for the final evaluation only)")
    if cfg.scenario_names:
        held = set(heldout_names(cfg.scenario_config))
        bad = sorted(set(cfg.scenario_names) & held)
        if bad:
            raise ConfigError(f"{where}: scenarios.names includes held-out scenario(s) {bad}; "
                              f"held-out scenarios are for the final evaluation only")


def check_seeds(seeds: Any, what: str) -> tuple[int, ...]:
    """``seeds`` (a sequence of reset or training seeds given on the command line or in code)
    as a tuple of ints, or :class:`ConfigError` naming ``what`` and what is allowed: at least
    one, each an integer in [0, :data:`SEED_MAX`], none twice (a repeated seed would fly or
    train the same episodes again and count them twice)."""
    values = list(seeds) if isinstance(seeds, (list, tuple)) else [seeds]
    bad = [s for s in values if isinstance(s, bool) or not isinstance(s, numbers.Integral)
           or not 0 <= int(s) <= SEED_MAX]
    if not values or bad or len(set(values)) != len(values):
        why = (f"{bad[0]!r} is not allowed" if bad else "none given" if not values
               else "a seed is repeated")
        raise ConfigError(f"{what} {values!r}: {why}; expected distinct non-negative "
                          f"integers (at least one, each at most {SEED_MAX})")
    return tuple(int(s) for s in values)


def heldout_names(scenario_config: str) -> list[str]:
    """Names of the held-out split of a scenario library config."""
    from washout_gym.envs.scenarios import ScenarioLibrary

    return list(ScenarioLibrary.from_config(scenario_config).names("heldout"))


def split_names(scenario_config: str, split: str) -> list[str]:
    """The scenario names of ``split`` in the library config ``scenario_config``, sorted."""
    from washout_gym.envs.scenarios import ScenarioLibrary

    return list(ScenarioLibrary.from_config(scenario_config).names(split))


__all__ = ["SEED_MAX", "TRAINING_SPLITS", "EnvSpec", "check_not_heldout", "check_seeds",
           "heldout_names", "read_env_spec", "split_names"]
