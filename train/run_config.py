"""Shared pieces of the tune / train / evaluate configs: the env block and split checks.

An ``env`` block names an env config and constructor overrides::

    env:
      config: env/spms.yaml     # shipped name or path
      overrides: {}             # top-level env keys (sim, reward, action, scenarios, ...)

It is read strictly and validated by building the :class:`EnvConfig` once, so a mistake shows
when the config is loaded, not halfway through a run.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

from washout_gym.envs.config import Reader
from washout_gym.envs.config.env import EnvConfig, load_env_config
from washout_gym.envs.errors import ConfigError

TRAINING_SPLITS = ("train", "validation")
"""Splits a tuner or a learner may look at. ``heldout`` is for the final evaluation only."""


@dataclass(frozen=True)
class EnvSpec:
    """An env config name/path plus constructor overrides (JSON/YAML-able)."""

    config: str = "env/spms.yaml"
    overrides: dict[str, Any] = field(default_factory=dict)

    def build(self, **more: Any) -> EnvConfig:
        """The EnvConfig with ``overrides`` and then ``more`` applied (dict keys ``sim``,
        ``reward`` and ``scenarios`` merge one level deep)."""
        ov = copy.deepcopy(self.overrides)
        for k, v in more.items():
            if k in ("sim", "reward", "scenarios") and isinstance(v, dict) and \
                    isinstance(ov.get(k), dict):
                ov[k] = {**ov[k], **v}
            else:
                ov[k] = v
        return load_env_config(self.config, **ov)

    def to_dict(self) -> dict[str, Any]:
        return {"config": self.config, "overrides": copy.deepcopy(self.overrides)}

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> EnvSpec:
        if not data:
            return cls()
        return cls(str(data.get("config", "env/spms.yaml")), dict(data.get("overrides") or {}))


def read_env_spec(r: Reader, default_config: str) -> EnvSpec:
    """Read an ``env`` block (see the module docstring) and check it builds."""
    config = r.str("config", default=default_config)
    overrides = r.raw("overrides", default={}) or {}
    if not isinstance(overrides, dict):
        raise r.error("overrides", overrides, "a mapping of env config keys to values")
    r.finish()
    if isinstance(overrides.get("reference"), str):  # a tuned set made by another command
        from washout_gym.train.prerequisites import require_reference

        require_reference(overrides["reference"], f"{r.source}: key '{r.prefix}overrides."
                                                  f"reference'")
    spec = EnvSpec(config, dict(overrides))
    cfg = spec.build()
    check_not_heldout(cfg, f"{r.source}: key '{r.prefix}'")
    return spec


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


def heldout_names(scenario_config: str) -> list[str]:
    """Names of the held-out split of a scenario library config."""
    from washout_gym.envs.scenarios import ScenarioLibrary

    return list(ScenarioLibrary.from_config(scenario_config).names("heldout"))


def split_names(scenario_config: str, split: str) -> list[str]:
    from washout_gym.envs.scenarios import ScenarioLibrary

    return list(ScenarioLibrary.from_config(scenario_config).names(split))
