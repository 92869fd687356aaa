"""A context agent: a small network that reads the flight's context from the observation's cue
features and chooses, every agent step, one vector of a bank of tuned static vectors.

The bank (``washout-gym tune --bank channel-band``: one vector per dominant channel x band of
the training scenarios, plus one for all of them) and the network are fitted offline by
``washout-gym fit-context`` (:mod:`washout_gym.train.learning.context`). The agent acts in the plain
env (one action entry per exposed parameter): its action is the chosen vector itself, so it needs no
special env, only the observation's ``cue_features`` block (docs/physics.md §8.4), which is
causal: the choice depends on the cues flown so far, never on the flight's future or name.

File format (JSON, data only; nothing in it runs as code)::

    {"format": "washout-gym/agent", "kind": "context", "name": ...,
     "action_names": [...],                     # the exposed parameters, in order
     "labels": [...], "vectors": [[...], ...],  # the bank: K vectors in action coordinates
     "layers": [{"weight": [[...]], "bias": [...]}, ...],   # tanh MLP, features -> K logits
     "choice": "argmax" | "blend",
     "default": "all", "warmup_steps": 30,     # the default vector for the first decisions
     "hold_steps": 50, "margin": 0.2,          # then: switch at most every hold_steps, and
                                               # only to a vector more likely by margin
     "env": {...}, "fit": {...}}                # provenance; the fit's settings and scores

The agent is stateful, as a recurrent policy is: ``predict(obs, state, episode_start)`` in
Stable-Baselines3's convention, the state being each member's decisions since its episode
started and its current vector (None starts every member afresh). Before the context can be
read (the first ``warmup_steps`` decisions) it flies the bank's ``default`` vector; after that
it holds a vector for at least ``hold_steps`` decisions and leaves it only for one whose
probability is higher by ``margin``: every switch leaves the cab in a state (tilt, position,
velocity) that the new vector has to wash out, and a vector of a bank tuned with
``switch_in_s`` was tuned for being switched in from the default after that time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.base import AGENT_FORMAT, Agent, read_agent_json
from washout_gym.agents.provenance import verified_env_spec
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.cue_features import N_FEATURES
from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.io import atomic_write_json
from washout_gym.envs.util.reading import real_array
from washout_gym.envs.util.text import quote, show

CHOICES: tuple[str, ...] = ("argmax", "blend")
"""How the logits become an action: the most likely vector, or the probability-weighted blend
of the vectors (in action coordinates)."""

MAX_WIDTH = 4096
"""Largest layer width a context file may declare (a bound on what loading allocates)."""

FILE_KEYS: tuple[str, ...] = ("format", "kind", "name", "action_names", "labels", "vectors",
                              "layers", "choice", "default", "warmup_steps", "hold_steps",
                              "margin", "env", "fit")
"""The keys a context agent file may have (any other is an error: a misspelt ``hold_step``
would otherwise load with the default hold)."""

REQUIRED_KEYS: tuple[str, ...] = ("format", "kind", "action_names", "labels", "vectors",
                                  "layers")
"""The keys a context agent file must have."""

LOGIT_BOUND = 1e100
"""Largest logit a context network may be able to reach (far above any fitted network's,
far below overflow)."""


def feature_slice(cfg: EnvConfig) -> slice:
    """Where the ``cue_features`` block sits in the observation of the env ``cfg``; a
    :class:`CheckpointError` if that observation has none."""
    from washout_gym.envs.observation import block_slices, select_blocks

    found = block_slices(len(cfg.action), select_blocks(cfg.observation)).get("cue_features")
    if found is not None:
        return found
    raise CheckpointError(f"env {cfg.name!r}: its observation has no 'cue_features' block, "
                          f"which a context agent reads; allowed: an env whose "
                          f"observation.blocks include it (the default: all blocks)")


def mlp_logits(layers: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
               x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(B, K)`` logits of a tanh MLP (tanh on every layer but the last) at ``(B, F)``."""
    h = x
    for i, (w, b) in enumerate(layers):
        h = h @ w.T + b
        if i < len(layers) - 1:
            h = np.tanh(h)
    return h


class ContextAgent(Agent):
    """Chooses a bank vector from the cue features every step (module docstring).

    Args:
        vectors: ``(K, d)`` the bank, in action coordinates. labels: their contexts.
        layers: ``[(weight (out, in), bias (out,)), ...]`` of the MLP, 30 features in, K out.
        action_names: the exposed parameters. choice: :data:`CHOICES`.
        env_spec: the env it was fitted for. fit: the fit's settings and scores (kept on save).
    """

    kind = "context"

    def __init__(self, vectors: Any, labels: Any, layers: Any, action_names: tuple[str, ...],
                 choice: str = "argmax", name: str | None = None,
                 env_spec: dict[str, Any] | None = None,
                 fit: dict[str, Any] | None = None, default: str | None = None,
                 warmup_steps: int = 0, hold_steps: int = 1, margin: float = 0.0) -> None:
        super().__init__(name, tuple(action_names), env_spec)
        v = np.asarray(vectors, dtype=np.float64)
        if v.ndim != 2 or v.shape[0] < 1 or v.shape[1] != len(action_names):
            raise CheckpointError(f"context agent: vectors of shape {v.shape}, expected "
                                  f"(K, {len(action_names)})")
        if not np.isfinite(v).all() or (np.abs(v) > 1.0 + 1e-9).any():
            raise CheckpointError("context agent: every vector entry must be finite and in "
                                  "[-1, 1]")
        self.vectors = np.clip(v, -1.0, 1.0)
        self.labels = tuple(str(x) for x in labels)
        if len(self.labels) != v.shape[0]:
            raise CheckpointError(f"context agent: {len(self.labels)} labels for "
                                  f"{v.shape[0]} vectors")
        if choice not in CHOICES:
            raise CheckpointError(f"context agent: choice {choice!r} is not allowed; "
                                  f"expected one of {list(CHOICES)}")
        self.choice = choice
        self.layers = _check_layers(layers, N_FEATURES, v.shape[0])
        self.fit = dict(fit or {})
        if default is not None and default not in self.labels:
            raise CheckpointError(f"context agent: default {default!r} is not one of the "
                                  f"bank's labels {list(self.labels)}")
        self.default = None if default is None else self.labels.index(default)
        for key, val, lo in (("warmup_steps", warmup_steps, 0), ("hold_steps", hold_steps, 1)):
            if isinstance(val, bool) or not isinstance(val, int) or not lo <= val <= 10**7:
                raise CheckpointError(f"context agent: {key} must be an integer in "
                                      f"[{lo}, 10^7], got {val!r}")
        if isinstance(margin, bool) or not (isinstance(margin, (int, float)) and
                                            0.0 <= margin <= 1.0):
            raise CheckpointError(f"context agent: margin must be in [0, 1], got {margin!r}")
        if warmup_steps and self.default is None:
            raise CheckpointError("context agent: warmup_steps needs a default vector")
        self.warmup_steps, self.hold_steps, self.margin = warmup_steps, hold_steps, float(margin)
        self._features = slice(0, 0)

    def bind(self, cfg: EnvConfig) -> None:
        """As :meth:`Agent.bind`, and find the cue features in the observation; a
        :class:`CheckpointError` if the env has an action bank (this agent acts with one entry per
        parameter) or its observation has no cue features."""
        super().bind(cfg)
        if cfg.bank is not None:
            raise CheckpointError(f"context agent {self.name!r} acts with one entry per "
                                  f"parameter; the env {cfg.name!r} has an action bank")
        self._features = feature_slice(cfg)

    def probabilities(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """``(B, K)`` the network's probability of each bank vector at observations ``obs``."""
        from washout_gym.envs.observation import FEATURE_SCALE

        x = np.asarray(obs, dtype=np.float64)[:, self._features] * FEATURE_SCALE
        z = mlp_logits(self.layers, x)
        z -= z.max(axis=1, keepdims=True)
        p = np.exp(z)
        return np.asarray(p / p.sum(axis=1, keepdims=True))

    def _act(self, obs: NDArray[np.float32], deterministic: bool) -> NDArray[np.float32]:
        """Stateless: every member as at the first decision after its warm-up."""
        p = self.probabilities(obs)
        a = self.vectors[np.argmax(p, axis=1)] if self.choice == "argmax" else p @ self.vectors
        return np.asarray(np.clip(a, -1.0, 1.0), dtype=np.float32)

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        """Actions for ``obs`` (``(D,)`` or ``(B, D)``) and the new state ``(steps, current,
        since)`` (per member: decisions taken, the vector in force, decisions since it was
        chosen); ``episode_start`` ``(B,)`` restarts members (module docstring)."""
        o = np.asarray(obs, dtype=np.float32)
        single = o.ndim == 1
        batch = o[None] if single else o
        n = batch.shape[0]
        if state is None:
            state = (np.zeros(n, np.int64), np.full(n, -1, np.int64), np.zeros(n, np.int64))
        steps, current, since = (np.array(x, dtype=np.int64).reshape(n) for x in state)
        if episode_start is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(n)
            steps[start], current[start], since[start] = 0, -1, 0
        p = self.probabilities(batch)
        if self.choice == "blend":
            a = p @ self.vectors
            if self.default is not None:
                a[steps < self.warmup_steps] = self.vectors[self.default]
        else:
            best = np.argmax(p, axis=1)
            rows = np.arange(n)
            warm = steps < self.warmup_steps
            fresh = current < 0
            better = p[rows, best] > p[rows, np.maximum(current, 0)] + self.margin
            change = ~warm & (fresh | ((since >= self.hold_steps) & better))
            current = np.where(change, best, current)
            since = np.where(change, 1, since + 1)     # decisions it has been in force
            # warm-up needs a default (checked in __init__): there ``current`` is still -1
            a = self.vectors[np.where(warm, self.default or 0, current)]
        steps = steps + 1
        act = np.asarray(np.clip(a, -1.0, 1.0), dtype=np.float32)
        return (act[0] if single else act), (steps, current, since)

    def to_dict(self, folder: Path | None = None) -> dict[str, Any]:
        """The agent file's content; ``folder``: where it is written (its env spec's paths become
        relative to it, with hashes, :mod:`washout_gym.agents.provenance`)."""
        env = self.file_env_spec(folder)
        return {"format": AGENT_FORMAT, "kind": self.kind, "name": self.name,
                "action_names": list(self.action_names or ()), "labels": list(self.labels),
                "vectors": self.vectors.tolist(),
                "layers": [{"weight": w.tolist(), "bias": b.tolist()} for w, b in self.layers],
                "choice": self.choice,
                "default": None if self.default is None else self.labels[self.default],
                "warmup_steps": self.warmup_steps, "hold_steps": self.hold_steps,
                "margin": self.margin, "env": env, "fit": self.fit}

    def save(self, path: str | Path) -> Path:
        """Write the agent as JSON to ``path`` atomically; returns the path written."""
        return atomic_write_json(path, self.to_dict(Path(path).parent))

    @classmethod
    def load(cls, path: str | Path, name: str | None = None, trust: bool = False
             ) -> ContextAgent:
        """Read a context agent file written by :meth:`save` (``washout-gym fit-context``), its
        env spec's recorded hashes checked (``trust`` accepts a spec without them); a
        :class:`CheckpointError` naming the file when it is unreadable or lacks a field."""
        p, data = read_agent_json(path, cls.kind, "context agent file",
                                  " (expected 'kind': 'context', written by `washout-gym "
                                  "fit-context`)")
        where = f"context agent file {show(p)}"
        unknown = sorted(set(data) - set(FILE_KEYS))
        missing = sorted(k for k in REQUIRED_KEYS if k not in data)
        if unknown or missing:
            raise CheckpointError(
                f"{where}: " + (f"unknown key(s) {quote(unknown)} (misspelt?)" if unknown else
                                f"missing key(s) {missing}") + f"; allowed keys: "
                f"{list(FILE_KEYS)}, required {list(REQUIRED_KEYS)}")
        env = verified_env_spec(data.get("env"), p.parent, str(p), trust)
        layers = data["layers"]
        if not isinstance(layers, list) or not layers:
            raise CheckpointError(f"{where}: 'layers' must be a non-empty list of "
                                  f"{{weight, bias}}")
        arrays = []
        for i, layer in enumerate(layers):
            if not isinstance(layer, dict) or set(layer) != {"weight", "bias"}:
                got = sorted(layer) if isinstance(layer, dict) else layer
                raise CheckpointError(f"{where}: layers[{i}] must be a mapping with exactly "
                                      f"the keys 'weight' and 'bias', got {quote(got)}")
            arrays.append((real_array(layer["weight"], f"{where}: layers[{i}].weight",
                                      CheckpointError, 2),
                           real_array(layer["bias"], f"{where}: layers[{i}].bias",
                                      CheckpointError, 1)))
        names, labels = data["action_names"], data["labels"]
        for key, val in (("action_names", names), ("labels", labels)):
            if not isinstance(val, list) or not all(isinstance(x, str) for x in val):
                raise CheckpointError(f"{where}: {key!r} must be a list of strings, got "
                                      f"{quote(val)}")
        agent = cls(real_array(data["vectors"], f"{where}: 'vectors'", CheckpointError, 2),
                    labels, arrays, tuple(names),
                    choice=data.get("choice", "argmax"), name=name or data.get("name"),
                    env_spec=env, fit=data.get("fit"), default=data.get("default"),
                    warmup_steps=data.get("warmup_steps", 0),
                    hold_steps=data.get("hold_steps", 1), margin=data.get("margin", 0.0))
        agent.check_outputs(where)
        return agent

    def check_outputs(self, where: str) -> None:
        """A :class:`CheckpointError` unless the network's outputs are finite wherever it can
        be: its logits on probe inputs (zeros and deterministic points across the features'
        scaled range) must give finite probabilities, and with hidden (tanh, so bounded)
        layers the largest logit the last layer can reach must be finite with room to spare.
        Weights of 1e308 would otherwise overflow to NaN probabilities, and ``argmax`` of NaN
        silently flies vector 0."""
        w, b = self.layers[-1]
        if len(self.layers) > 1:
            with np.errstate(over="ignore", invalid="ignore"):
                reach = np.abs(w).sum(axis=1) + np.abs(b)
            if not (np.isfinite(reach).all() and float(reach.max()) < LOGIT_BOUND):
                raise CheckpointError(f"{where}: the last layer can reach logits beyond "
                                      f"{LOGIT_BOUND:g} (weights too large: the probabilities "
                                      f"would overflow to NaN); refused")
        rng = np.random.default_rng(0)
        probe = np.concatenate([np.zeros((1, N_FEATURES)),
                                rng.uniform(-3.0, 3.0, size=(15, N_FEATURES))])
        with np.errstate(all="ignore"):
            z = mlp_logits(self.layers, probe)
            z = z - z.max(axis=1, keepdims=True)
            p = np.exp(z)
            p = p / p.sum(axis=1, keepdims=True)
        if not np.isfinite(p).all():
            raise CheckpointError(f"{where}: the network's probabilities are not finite on a "
                                  f"probe input (weights too large: logits overflow); refused "
                                  f"rather than let argmax of NaN fly vector 0")


def _check_layers(layers: Any, n_in: int, n_out: int
                  ) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """The MLP's layers as arrays, checked: shapes chain from ``n_in`` to ``n_out``, widths
    bounded, every number finite."""
    if not isinstance(layers, (list, tuple)) or not layers:
        raise CheckpointError("context agent: 'layers' must be a non-empty list")
    out = []
    width = n_in
    for i, layer in enumerate(layers):
        try:
            w = np.asarray(layer[0], dtype=np.float64)
            b = np.asarray(layer[1], dtype=np.float64)
        except (TypeError, ValueError, IndexError) as exc:
            raise CheckpointError(f"context agent: layer {i} is not (weight, bias) arrays of "
                                  f"numbers ({exc})") from None
        if w.ndim != 2 or w.shape[1] != width or w.shape[0] > MAX_WIDTH or \
                b.shape != (w.shape[0],):
            raise CheckpointError(f"context agent: layer {i} has weight {w.shape} and bias "
                                  f"{b.shape}; expected ({'K' if i == len(layers) - 1 else 'h'}"
                                  f", {width}) and matching bias, widths <= {MAX_WIDTH}")
        if not (np.isfinite(w).all() and np.isfinite(b).all()):
            raise CheckpointError(f"context agent: layer {i} holds non-finite numbers")
        out.append((w, b))
        width = w.shape[0]
    if width != n_out:
        raise CheckpointError(f"context agent: the last layer gives {width} logits for "
                              f"{n_out} bank vectors")
    return out
