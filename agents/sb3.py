"""Trained Stable-Baselines3 policies (PPO, SAC, TD3, sb3-contrib's RecurrentPPO) as agents.

A checkpoint is one ``.zip`` (:mod:`washout_gym.agents.checkpoint`): the SB3 model plus, when
VecNormalize was used, its running statistics as arrays (observations are normalised with them
at predict time if observation normalisation was on). Loading it runs no code from the file.
Next to it the training run writes ``env.json`` (the env config the model was trained on, with
paths relative to the run folder and the SHA-256 of every file it names,
:mod:`washout_gym.agents.provenance`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.algorithms import RECURRENT, algorithm_class
from washout_gym.agents.base import Agent, require_file
from washout_gym.agents.checkpoint import (
    NormalizationStats,
    legacy_stats,
    load_model,
    save_checkpoint,
)
from washout_gym.agents.provenance import portable_env_spec, verified_env_spec
from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.io import atomic_write_json
from washout_gym.envs.util.reading import read_json
from washout_gym.envs.util.text import quote

RUN_ENV_FORMAT = "washout-gym/run-env/1"
"""The ``format`` of a run's ``env.json``."""


def resolve_checkpoint(path: str | Path) -> Path:
    """A checkpoint file; a run folder resolves to its ``best.zip`` (else ``last.zip``)."""
    p = Path(path)
    if p.is_dir():
        for stem in ("best.zip", "last.zip"):
            if (p / stem).is_file():
                return p / stem
        raise CheckpointError(f"run folder {str(p)!r} holds no checkpoint (best.zip or "
                              f"last.zip)")
    return require_file(p, "checkpoint")


def run_env_record(folder: Path, algo: str, action_names: list[str] | tuple[str, ...],
                   env_spec: dict[str, Any]) -> dict[str, Any]:
    """What ``folder/env.json`` holds: algorithm, action names and the env spec (portable
    paths and hashes)."""
    return {"format": RUN_ENV_FORMAT, "algo": algo, "action_names": list(action_names),
            "env": portable_env_spec(env_spec, folder)}


def write_run_env(folder: Path, algo: str, action_names: list[str] | tuple[str, ...],
                  env_spec: dict[str, Any]) -> Path:
    """Write ``folder/env.json`` (:func:`run_env_record`)."""
    return atomic_write_json(folder / "env.json",
                             run_env_record(folder, algo, action_names, env_spec))


def check_resumed_run_env(folder: Path, algo: str, action_names: list[str] | tuple[str, ...],
                          env_spec: dict[str, Any]) -> None:
    """Refuse to continue the run in ``folder`` in another env than its ``env.json`` records:
    its checkpoints were trained there, and a resumed run rewrites ``env.json``, so its
    ``best.zip`` would be loaded with actions and observations of another meaning. A
    :class:`CheckpointError` naming what differs (the algorithm, the action names, the env
    config, an override or a file's path or content; files only where ``env.json`` records
    them); nothing without an ``env.json``."""
    side = folder / "env.json"
    if not side.is_file():
        return
    old = read_json(side, "run metadata", CheckpointError)
    if not isinstance(old, dict):
        raise CheckpointError(f"{side}: must be a JSON object")
    new = run_env_record(folder, algo, action_names, env_spec)
    env = old.get("env")
    old_env: dict[str, Any] = env if isinstance(env, dict) else {}
    diffs = [k for k in ("algo", "action_names") if old.get(k) != new[k]]
    diffs += [f"env.{k}" for k in ("config", "overrides") if old_env.get(k) != new["env"][k]]
    files = old_env.get("files")   # absent in an older washout-gym's env.json
    old_files: dict[str, Any] = files if isinstance(files, dict) else {}
    if "files" in old_env:
        diffs += [f"env.files[{role!r}]" for role in sorted({*old_files, *new["env"]["files"]})
                  if old_files.get(role) != new["env"]["files"].get(role)]
    if diffs:
        raise CheckpointError(
            f"--resume: the run in {str(folder)!r} was trained in another env than this "
            f"config gives ({', '.join(diffs)} differ from its env.json); its checkpoints "
            f"belong to that env, so nothing was changed. Resume with the run's own config "
            f"(`washout-gym train --config {folder / 'config.yaml'} --output {folder} "
            f"--resume`), or train into another --output")


def read_run_env(folder: Path, trust: bool = False) -> tuple[tuple[str, ...] | None,
                                                             dict[str, Any] | None]:
    """``(action_names, env_spec)`` of ``folder/env.json`` (paths resolved and hashes checked),
    ``(None, None)`` if there is none."""
    side = folder / "env.json"
    if not side.is_file():
        return None, None
    meta = read_json(side, "run metadata", CheckpointError)
    if not isinstance(meta, dict):
        raise CheckpointError(f"{side}: must be a JSON object")
    names = meta.get("action_names") or ()
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise CheckpointError(f"{side}: 'action_names' must be a list of names, got "
                              f"{quote(names)}")
    return tuple(names) or None, verified_env_spec(meta.get("env"), folder, str(side), trust)


class SB3Agent(Agent):
    """A trained SB3 model acting through ``model.predict``.

    Args:
        model: the loaded SB3 algorithm.
        algo: "ppo", "sac", "td3" or "recurrent_ppo" (whose LSTM state :meth:`predict`
            carries between calls, reset where ``episode_start`` is true).
        stats: normalisation statistics whose observation part applies at predict time (None:
            the raw observation).
    """

    def __init__(self, model: Any, algo: str, name: str | None = None,
                 action_names: tuple[str, ...] | None = None,
                 env_spec: dict[str, Any] | None = None,
                 stats: NormalizationStats | None = None) -> None:
        self.kind = algo
        super().__init__(name or algo, action_names, env_spec)
        self.model = model
        self.algo = algo
        self.stats = stats

    def _act(self, obs: NDArray[np.float32], deterministic: bool) -> NDArray[np.float32]:
        if self.stats is not None:
            obs = self.stats.normalize_obs(obs)
        a, _ = self.model.predict(obs, deterministic=deterministic)
        return np.clip(np.asarray(a, dtype=np.float32), -1.0, 1.0)

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        """SB3's ``predict``; a recurrent model gets and returns its LSTM ``state`` (None: a
        fresh one), reset for the members whose ``episode_start`` is true."""
        if self.algo not in RECURRENT:
            return super().predict(obs, state, episode_start, deterministic)
        o = np.asarray(obs, dtype=np.float32)
        single = o.ndim == 1
        batch = o[None] if single else o
        if self.stats is not None:
            batch = self.stats.normalize_obs(batch)
        starts = np.ones(len(batch), dtype=bool) if episode_start is None else \
            np.asarray(episode_start, dtype=bool).reshape(len(batch))
        a, state = self.model.predict(batch, state=state, episode_start=starts,
                                      deterministic=deterministic)
        a = np.clip(np.asarray(a, dtype=np.float32), -1.0, 1.0)
        return (a[0] if single else a), state

    def save(self, path: str | Path) -> Path:
        """Write the model and its normalisation statistics as one checkpoint zip at ``path``
        (atomically) and, with an env spec, ``env.json`` beside it; returns ``path``."""
        p = Path(path)
        save_checkpoint(self.model, p, self.stats)
        if self.env_spec is not None:
            write_run_env(p.parent, self.algo, self.action_names or (), self.env_spec)
        return p

    @classmethod
    def load(cls, path: str | Path, name: str | None = None, algo: str = "ppo",
             trust: bool = False) -> SB3Agent:
        """Load a checkpoint (a ``.zip`` or a run folder) without running code from it;
        ``trust``: allow pickled content (see :mod:`washout_gym.agents.checkpoint`)."""
        algorithm_class(algo)
        p = resolve_checkpoint(path)
        model, contents = load_model(p, algo, trust=trust)
        stats = contents.stats if contents.stats is not None else legacy_stats(p, trust)
        action_names, env_spec = read_run_env(p.parent, trust)
        return cls(model, algo, name=name, action_names=action_names, env_spec=env_spec,
                   stats=stats)
