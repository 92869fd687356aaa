"""The reference drive: a = 0, i.e. the deterministic FSAA washout with the reference
parameter set of the env config (docs/physics.md §8 and §9)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.base import AGENT_FORMAT, Agent, read_agent_json
from washout_gym.agents.io import atomic_write_json


class ReferenceAgent(Agent):
    """Always returns the zero action (the reference washout parameters)."""

    kind = "reference"

    def __init__(self, name: str | None = None, n_actions: int | None = None) -> None:
        super().__init__(name)
        self.n_actions: int | None = n_actions

    def _act(self, obs: NDArray[np.float32], deterministic: bool) -> NDArray[np.float32]:
        if self.n_actions is None:
            raise RuntimeError("ReferenceAgent: call bind(env_config) (or pass n_actions) "
                               "before predict()")
        return np.zeros((obs.shape[0], self.n_actions), dtype=np.float32)

    def save(self, path: str | Path) -> Path:
        """Write the agent (its kind and name: it has no parameters) to ``path`` atomically;
        returns the path written."""
        return atomic_write_json(path, {"format": AGENT_FORMAT, "kind": self.kind,
                                        "name": self.name})

    @classmethod
    def load(cls, path: str | Path, name: str | None = None) -> ReferenceAgent:
        """Read a reference agent file written by :meth:`save`; ``name`` replaces the file's."""
        _, data = read_agent_json(path, cls.kind, "reference agent file")
        return cls(name or data.get("name"))
