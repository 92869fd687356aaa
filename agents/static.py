"""A static parameter vector: one action for the whole flight (the tuner's output).

File format (JSON, written by ``washout-gym tune``)::

    {"format": "washout-gym/agent", "kind": "static", "name": ...,
     "action_names": [...], "action": [...],          # normalised, in [-1, 1]
     "params": {name: value, ...},                    # the same vector in SI units
     "train_score": ..., "env": {"config": ..., "overrides": {...}}, "tuner": {...}}
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.base import AGENT_FORMAT, Agent, read_agent_json
from washout_gym.agents.provenance import portable_env_spec, verified_env_spec
from washout_gym.envs.errors import CheckpointError
from washout_gym.envs.io import atomic_write_json
from washout_gym.envs.text import quote


class StaticAgent(Agent):
    """Returns the same action vector every step.

    Args:
        action: ``(d,)`` normalised washout parameters in [-1, 1].
        action_names: the exposed parameters the entries belong to, in order.
        params: the same vector in SI units (for reports; not used to act).
        train_score: the tuner's objective (mean episode return on the training scenarios).
        env_spec: the env config the vector was tuned on.
        extra: any further metadata (tuner settings), kept on save.
    """

    kind = "static"

    def __init__(self, action: Any, action_names: tuple[str, ...],
                 name: str | None = None, params: dict[str, float] | None = None,
                 train_score: float | None = None, env_spec: dict[str, Any] | None = None,
                 extra: dict[str, Any] | None = None) -> None:
        super().__init__(name, tuple(action_names), env_spec)
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (len(self.action_names or ()),):
            raise CheckpointError(f"static agent: {a.size} values for "
                                  f"{len(self.action_names or ())} action names")
        if not np.isfinite(a).all() or (np.abs(a) > 1.0 + 1e-9).any():
            raise CheckpointError("static agent: every action entry must be finite and in "
                                  f"[-1, 1], got {quote(a.tolist(), 400)}")
        self.action = np.clip(a, -1.0, 1.0)
        self.params = dict(params or {})
        self.train_score = train_score
        self.extra = dict(extra or {})

    def _act(self, obs: NDArray[np.float32], deterministic: bool) -> NDArray[np.float32]:
        return np.broadcast_to(self.action.astype(np.float32),
                               (obs.shape[0], self.action.size)).copy()

    def to_dict(self, folder: Path | None = None) -> dict[str, Any]:
        """The agent file's content; ``folder``: where it is written (its env spec's paths
        become relative to it, with hashes, :mod:`washout_gym.agents.provenance`)."""
        env = self.env_spec
        if env is not None and folder is not None:
            env = portable_env_spec(env, folder)
        return {
            "format": AGENT_FORMAT, "kind": self.kind, "name": self.name,
            "action_names": list(self.action_names or ()),
            "action": [float(x) for x in self.action],
            "params": {k: float(v) for k, v in self.params.items()},
            "train_score": None if self.train_score is None else float(self.train_score),
            "env": env, **self.extra,
        }

    def save(self, path: str | Path) -> Path:
        return atomic_write_json(path, self.to_dict(Path(path).parent))

    @classmethod
    def load(cls, path: str | Path, name: str | None = None, trust: bool = False
             ) -> StaticAgent:
        p, data = read_agent_json(path, cls.kind, "static agent file",
                                  " (expected 'kind': 'static', written by `washout-gym tune`)")
        env = verified_env_spec(data.get("env"), p.parent, str(p), trust)
        try:
            extra = {k: v for k, v in data.items() if k not in
                     ("format", "kind", "name", "action_names", "action", "params",
                      "train_score", "env")}
            score = data.get("train_score")
            return cls(data["action"], tuple(data["action_names"]),
                       name=name or data.get("name"), params=data.get("params"),
                       train_score=None if score is None or not math.isfinite(score)
                       else float(score),
                       env_spec=env, extra=extra)
        except (KeyError, TypeError) as exc:
            raise CheckpointError(f"static agent file {str(p)!r} lacks a field: {exc}") from exc
