"""A linear feedback policy over the env's observation: the closed-loop policy search's agent
(``washout-gym tune --policy``, :mod:`washout_gym.train.tuning.policy_search`).

Every decision it reads some observation blocks (by default the cue features and the cab's own
pose and velocity: causal, nothing about the flight's future), standardises them with the
means and standard deviations measured on the training decisions of the zero policy, and acts

    a = clip(W z + b, -1, 1),     z = (x[blocks] - mean) / std,

in the env it was searched in, whose action map is centred on the tuned static vector
(``a = 0`` is that vector: env config ``reference:`` a static agent file, action ranges
``span``; docs/physics.md §8.8, §9.6). ``W = 0, b = 0`` is the tuned vector exactly. Entries of
the action the search does not drive have zero rows in ``W`` and ``b``.

File format (JSON, data only; nothing in it runs as code)::

    {"format": "washout-gym/agent", "kind": "policy", "name": ...,
     "action_names": [...],            # the exposed parameters (the env's action mapping)
     "outputs": [...],                 # the action entries, in order (parameters, then the
                                       # motion-command entries of the env, if any)
     "features": ["cue_features", ...],   # the observation blocks read, in observation order
     "mean": [...], "std": [...],      # standardisation of the F features
     "weight": [[...], ...], "bias": [...],   # (A, F) and (A,)
     "env": {...}, "search": {...}}    # provenance: the env it acts in, the search's record
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.base import AGENT_FORMAT, Agent, read_agent_json
from washout_gym.agents.provenance import verified_env_spec
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.io import atomic_write_json

Array = NDArray[np.float64]

MAX_FEATURES = 512
"""The most features a policy file may declare (a bound on what loading allocates)."""


def action_entry_names(cfg: EnvConfig) -> tuple[str, ...]:
    """The names of an env's action entries, in order: its exposed parameters (or bank
    weights), then its motion-command entries."""
    names: list[str] = []
    if cfg.parameter_size:
        names += [f"bank:{lab}" for lab in cfg.bank.labels] if cfg.bank is not None else \
            [p.name for p in cfg.action]
    names += list(cfg.motion.names) if cfg.motion.size else []
    return tuple(names)


def feature_index(cfg: EnvConfig, blocks: tuple[str, ...]) -> NDArray[np.intp]:
    """The observation entries of ``blocks`` in the env ``cfg`` (observation order), or a
    :class:`CheckpointError` naming a block its observation lacks."""
    from washout_gym.envs.observation import block_slices, select_blocks

    sl = block_slices(cfg.action_size, select_blocks(cfg.observation))
    missing = [b for b in blocks if b not in sl]
    if missing:
        raise CheckpointError(f"env {cfg.name!r}: its observation has no block(s) {missing}; "
                              f"it has {list(sl)}")
    return np.concatenate([np.arange(sl[b].start, sl[b].stop) for b in blocks]).astype(np.intp)


def linear_actions(weight: Array, bias: Array, z: Array) -> Array:
    """Actions of K linear policies on their members, batched: ``weight`` ``(K, A, F)``,
    ``bias`` ``(K, A)``, ``z`` ``(K, S, F)`` standardised features of each policy's S members
    -> ``(K, S, A)`` ``clip(W z + b, -1, 1)``."""
    a = np.einsum("kaf,ksf->ksa", weight, z) + bias[:, None, :]
    return np.asarray(np.clip(a, -1.0, 1.0))


class PolicyAgent(Agent):
    """The linear policy of the module docstring.

    Args:
        weight: ``(A, F)``. bias: ``(A,)``. mean, std: ``(F,)`` the features' standardisation.
        features: the observation blocks read. outputs: the action entries' names.
        action_names: the exposed parameters. env_spec: the env it acts in.
        search: the search's record (kept on save).
    """

    kind = "policy"

    def __init__(self, weight: Any, bias: Any, mean: Any, std: Any, features: Any,
                 outputs: Any, action_names: tuple[str, ...], name: str | None = None,
                 env_spec: dict[str, Any] | None = None,
                 search: dict[str, Any] | None = None) -> None:
        super().__init__(name, tuple(action_names), env_spec)
        self.features = tuple(str(b) for b in features)
        self.outputs = tuple(str(n) for n in outputs)
        w = _finite(weight, "weight", 2)
        b = _finite(bias, "bias", 1)
        m = _finite(mean, "mean", 1)
        s = _finite(std, "std", 1)
        a_n, f_n = w.shape
        if not self.features or f_n > MAX_FEATURES or m.shape != (f_n,) or s.shape != (f_n,):
            raise CheckpointError(f"policy agent: weight {w.shape}, mean {m.shape}, std "
                                  f"{s.shape}: expected (A, F), (F,), (F,) with 1 <= F <= "
                                  f"{MAX_FEATURES} and at least one feature block")
        if b.shape != (a_n,) or len(self.outputs) != a_n:
            raise CheckpointError(f"policy agent: bias {b.shape} and {len(self.outputs)} "
                                  f"outputs for a weight of {a_n} rows")
        if (s <= 0.0).any():
            raise CheckpointError("policy agent: every feature std must be > 0")
        self.weight, self.bias, self.mean, self.std = w, b, m, s
        self.search = dict(search or {})
        self._index: NDArray[np.intp] | None = None

    def bind(self, cfg: EnvConfig) -> None:
        """As :meth:`Agent.bind`, and find the feature blocks in the observation; a
        :class:`CheckpointError` when the env's action entries are not the policy's outputs
        or its observation lacks a block or has another size for it."""
        super().bind(cfg)
        names = action_entry_names(cfg)
        if names != self.outputs:
            raise CheckpointError(f"policy agent {self.name!r} acts on {list(self.outputs)}; "
                                  f"the env {cfg.name!r} has the action entries {list(names)}")
        idx = feature_index(cfg, self.features)
        if idx.size != self.mean.size:
            raise CheckpointError(f"policy agent {self.name!r}: the blocks {list(self.features)}"
                                  f" are {idx.size} entries in env {cfg.name!r}, the policy "
                                  f"reads {self.mean.size}")
        self._index = idx

    def standardise(self, obs: NDArray[np.float32]) -> Array:
        """``(B, F)`` the standardised features of ``(B, D)`` observations."""
        if self._index is None:
            raise RuntimeError("PolicyAgent: call bind(env_config) before predict()")
        return (np.asarray(obs, dtype=np.float64)[:, self._index] - self.mean) / self.std

    def _act(self, obs: NDArray[np.float32], deterministic: bool) -> NDArray[np.float32]:
        z = self.standardise(obs)
        a = linear_actions(self.weight[None], self.bias[None], z[None])[0]
        return np.asarray(a, dtype=np.float32)

    def to_dict(self, folder: Path | None = None) -> dict[str, Any]:
        """The agent file's content; ``folder``: where it is written (its env spec's paths become
        relative to it, with hashes, :mod:`washout_gym.agents.provenance`)."""
        env = self.file_env_spec(folder)
        return {"format": AGENT_FORMAT, "kind": self.kind, "name": self.name,
                "action_names": list(self.action_names or ()), "outputs": list(self.outputs),
                "features": list(self.features), "mean": self.mean.tolist(),
                "std": self.std.tolist(), "weight": self.weight.tolist(),
                "bias": self.bias.tolist(), "env": env, "search": self.search}

    def save(self, path: str | Path) -> Path:
        """Write the agent as JSON to ``path`` atomically; returns the path written."""
        return atomic_write_json(path, self.to_dict(Path(path).parent))

    @classmethod
    def load(cls, path: str | Path, name: str | None = None, trust: bool = False
             ) -> PolicyAgent:
        """Read a policy agent file written by :meth:`save` (``washout-gym tune --policy``),
        its env spec's recorded hashes checked (``trust`` accepts a spec without them); a
        :class:`CheckpointError` naming the file when it is unreadable or lacks a field."""
        p, data = read_agent_json(path, cls.kind, "policy agent file",
                                  " (expected 'kind': 'policy', written by `washout-gym tune "
                                  "--policy`)")
        env = verified_env_spec(data.get("env"), p.parent, str(p), trust)
        try:
            return cls(data["weight"], data["bias"], data["mean"], data["std"],
                       data["features"], data["outputs"], tuple(data["action_names"]),
                       name=name or data.get("name"), env_spec=env, search=data.get("search"))
        except (KeyError, TypeError) as exc:
            raise CheckpointError(f"policy agent file {str(p)!r} lacks a field or has one of "
                                  f"the wrong type: {exc}") from exc


def _finite(value: Any, what: str, ndim: int) -> Array:
    """``value`` as a finite float64 array of ``ndim`` dimensions, or a CheckpointError."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"policy agent: {what} is not an array of numbers ({exc})") \
            from None
    if a.ndim != ndim or not np.isfinite(a).all():
        raise CheckpointError(f"policy agent: {what} must be a finite {ndim}-d array of "
                              f"numbers, got shape {a.shape}")
    return a
