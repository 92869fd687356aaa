"""The one interface of everything that chooses washout parameters.

An :class:`Agent` maps observations to actions with Stable-Baselines3's signature,
``predict(obs, state=None, episode_start=None, deterministic=True) -> (actions, state)``, so
the evaluation runs the reference drive, a tuned static vector and a trained policy alike.
Observations may be one ``(D,)`` vector or a ``(B, D)`` batch; actions come back with the
matching leading shape, float32, in [-1, 1] (the env's normalised washout parameters,
docs/physics.md §8).

An agent also says which environment it acts in: ``action_names`` (the exposed washout
parameters, in order; None for the reference drive, which fits any action set) and
``env_spec`` (``{"config": ..., "overrides": {...}}``, the env config it was tuned or trained
on; None = whatever the evaluation uses).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.provenance import portable_env_spec
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.reading import read_json
from washout_gym.envs.util.text import check_name, quote

AGENT_FORMAT = "washout-gym/agent"
"""The ``format`` field of the JSON agent files (reference and static agents)."""


class Agent(ABC):
    """Chooses washout parameters from observations (see the module docstring)."""

    kind: str = "agent"
    n_actions: int | None = None
    """The action size, set by :meth:`bind`."""

    def __init__(self, name: str | None = None,
                 action_names: tuple[str, ...] | None = None,
                 env_spec: dict[str, Any] | None = None) -> None:
        try:
            self.name = check_name(name or self.kind, "agent name")
        except ValueError as exc:
            raise CheckpointError(str(exc)) from None
        self.action_names = action_names
        self.env_spec = env_spec

    def file_env_spec(self, folder: Path | None) -> dict[str, Any] | None:
        """The env spec as an agent file written into ``folder`` holds it: its paths relative
        to ``folder``, with the SHA-256 of each file (:mod:`washout_gym.agents.provenance`);
        as it is when ``folder`` is None or the agent has no env spec."""
        if self.env_spec is None or folder is None:
            return self.env_spec
        return portable_env_spec(self.env_spec, folder)

    # ------------------------------------------------------------------------------------
    @abstractmethod
    def _act(self, obs: NDArray[np.float32], deterministic: bool) -> NDArray[np.float32]:
        """``(B, D)`` observations -> ``(B, d)`` actions in [-1, 1]."""

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        """SB3's ``predict``: actions for ``obs`` (``(D,)`` or ``(B, D)``); ``state`` is
        passed through (no agent here is recurrent)."""
        o = np.asarray(obs, dtype=np.float32)
        single = o.ndim == 1
        batch = o[None] if single else o
        a = np.asarray(self._act(batch, deterministic), dtype=np.float32)
        return (a[0] if single else a), state

    def bind(self, cfg: EnvConfig) -> None:
        """Check that this agent can act in the env described by ``cfg`` (same exposed
        parameters in the same order); raises :class:`CheckpointError` otherwise. Its action
        size is the env's (one weight per vector of an action bank)."""
        names = tuple(p.name for p in cfg.action)
        if self.action_names is not None and tuple(self.action_names) != names:
            raise CheckpointError(
                f"agent {self.name!r} was made for the action set {list(self.action_names)} "
                f"but the environment {cfg.name!r} exposes {list(names)}")
        self.n_actions = cfg.action_size

    def env_overrides(self, base: EnvConfig) -> dict[str, Any]:
        """Env-config overrides this agent needs on top of the evaluation's env ``base``
        (default none; the still cab widens the gains' action ranges down to 0)."""
        return {}

    def attach(self, batch: Any) -> None:
        """Given, before an evaluation's episodes, the env's
        :class:`~washout_gym.envs.episodes.EpisodeBatch` the agent acts in. Ignored by every
        agent but the model-predictive ones (:mod:`washout_gym.agents.mpc`), which read the
        cab's and the perception models' states (and, the preview bound only, the aircraft cue
        ahead) from it at each decision."""
        del batch

    def set_scenarios(self, names: Sequence[str]) -> None:
        """Told, before an evaluation's episodes, which scenario each batch member flies.
        Ignored by every agent but the per-scenario oracle (an upper bound, which is allowed
        to know)."""
        del names

    # ------------------------------------------------------------------------------------
    @abstractmethod
    def save(self, path: str | Path) -> Path:
        """Write the agent to ``path`` atomically; returns the path written."""

    @classmethod
    @abstractmethod
    def load(cls, path: str | Path, name: str | None = None) -> Agent:
        """Read an agent written by :meth:`save`; :class:`CheckpointError` naming the path
        when it is missing or unreadable."""


def require_file(path: str | Path, what: str) -> Path:
    """``path`` as a Path if it is an existing file, else a :class:`CheckpointError`."""
    p = Path(path)
    if not p.exists():
        raise CheckpointError(f"{what} {str(p)!r} does not exist")
    if not p.is_file():
        raise CheckpointError(f"{what} {str(p)!r} is not a file")
    return p


def read_agent_json(path: str | Path, kind: str, what: str, hint: str = "") -> tuple[Path, dict]:
    """Read an agent file written by an agent's ``save``: ``(path, data)``, or a
    :class:`CheckpointError` naming the path when it is missing, unreadable or of another
    ``kind``."""
    p = require_file(path, what)
    try:
        data = read_json(p, what, CheckpointError)
    except CheckpointError as exc:
        raise CheckpointError(f"{what} {str(p)!r} is unreadable: {exc}") from None
    if not isinstance(data, dict) or data.get("kind") != kind:
        got = data.get("kind") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(f"{str(p)!r} is not a {what}{hint} (kind {quote(got)})")
    return p, data
