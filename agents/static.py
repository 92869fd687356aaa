"""Static parameter vectors: one action for the whole flight.

* :class:`StaticAgent` -- the tuner's output, one vector for every scenario. File format
  (JSON, written by ``washout-gym tune``)::

    {"format": "washout-gym/agent", "kind": "static", "name": ...,
     "action_names": [...], "action": [...],          # normalised, in [-1, 1]
     "params": {name: value, ...},                    # the same vector in SI units
     "train_score": ..., "env": {"config": ..., "overrides": {...}}, "tuner": {...}}

* :class:`StillAgent` -- the anchor ``still``: the cab held still (every washout gain 0, no
  tilt), the floor any cueing must beat. No file.
* :class:`OracleAgent` -- the anchor ``oracle``: one vector per scenario, tuned on that
  scenario itself (an upper bound, not a result; written by ``washout-gym tune --oracle``,
  see :mod:`washout_gym.train.tuning.oracle`). It acts only after the evaluation has told it which
  scenario each batch member flies (:meth:`~washout_gym.agents.base.Agent.set_scenarios`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.base import AGENT_FORMAT, Agent, read_agent_json
from washout_gym.agents.provenance import portable_env_spec, verified_env_spec
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.io import atomic_write_json
from washout_gym.envs.util.reading import real_array
from washout_gym.envs.util.text import quote, show

ORACLE_FORMAT = "washout-gym/oracle"
"""The ``format`` field of an oracle file."""

STILL_GAINS: tuple[str, ...] = ("gain_x", "gain_y", "gain_z", "gain_roll", "gain_pitch",
                                "gain_yaw", "gain_tilt")
"""The washout gains the still cab sets to 0 (every path from the aircraft cues to the cab)."""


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
        env = self.file_env_spec(folder)
        return {
            "format": AGENT_FORMAT, "kind": self.kind, "name": self.name,
            "action_names": list(self.action_names or ()),
            "action": [float(x) for x in self.action],
            "params": {k: float(v) for k, v in self.params.items()},
            "train_score": None if self.train_score is None else float(self.train_score),
            "env": env, **self.extra,
        }

    def save(self, path: str | Path) -> Path:
        """Write the agent as JSON (:meth:`to_dict`) to ``path`` atomically; returns the path
        written."""
        return atomic_write_json(path, self.to_dict(Path(path).parent))

    @classmethod
    def load(cls, path: str | Path, name: str | None = None, trust: bool = False
             ) -> StaticAgent:
        """Read a static agent file written by :meth:`save` (``washout-gym tune``), its env spec's
        recorded hashes checked (``trust`` accepts a spec without them); a :class:`CheckpointError`
        naming the file when it is unreadable or lacks a field."""
        p, data = read_agent_json(path, cls.kind, "static agent file",
                                  " (expected 'kind': 'static', written by `washout-gym tune`)")
        env = verified_env_spec(data.get("env"), p.parent, str(p), trust)
        try:
            extra = {k: v for k, v in data.items() if k not in
                     ("format", "kind", "name", "action_names", "action", "params",
                      "train_score", "env")}
            score = data.get("train_score")
            action = real_array(data["action"], f"static agent file {show(p)}: 'action'",
                                CheckpointError, 1)  # numbers as numbers, not "0.5"
            return cls(action, tuple(data["action_names"]),
                       name=name or data.get("name"), params=data.get("params"),
                       train_score=None if score is None or not math.isfinite(score)
                       else float(score),
                       env_spec=env, extra=extra)
        except (KeyError, TypeError) as exc:
            raise CheckpointError(f"static agent file {str(p)!r} lacks a field: {exc}") from exc


class StillAgent(Agent):
    """The cab held still: every washout gain of :data:`STILL_GAINS` at 0, no tilt.

    The env's action ranges do not reach a gain of 0, so this agent widens the range of each
    gain down to 0 (:meth:`env_overrides`, applied by the evaluation) and acts -1 on the
    gains, 0 (the reference value) on every other exposed parameter."""

    kind = "still"

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self._action: NDArray[np.float32] | None = None

    def env_overrides(self, base: EnvConfig) -> dict[str, Any]:
        """Every gain of :data:`STILL_GAINS` exposed with a linear action range from 0 up to
        its upper bound in ``base`` (the reference value if not exposed there; 1 if that is
        not positive); the other exposed ranges unchanged."""
        ranges = {p.name: {"low": p.low, "high": p.high, "log": p.log} for p in base.action}
        for g in STILL_GAINS:
            ref = base.reference[g]
            hi = ranges.get(g, {}).get("high", ref)
            ranges[g] = {"low": 0.0, "high": hi if hi > 0.0 else 1.0, "log": False}
        return {"action": ranges}

    def bind(self, cfg: EnvConfig) -> None:
        """As :meth:`Agent.bind`; a :class:`CheckpointError` unless every gain of
        :data:`STILL_GAINS` is exposed with a range down to 0 (:meth:`env_overrides` applied)."""
        super().bind(cfg)
        names = [p.name for p in cfg.action]
        missing = [g for g in STILL_GAINS if g not in names]
        bad = [p.name for p in cfg.action if p.name in STILL_GAINS and p.low != 0.0]
        if missing or bad:
            raise CheckpointError(f"the still agent needs every gain exposed with a range down "
                                  f"to 0 (its env_overrides); missing {missing}, not reaching "
                                  f"0: {bad}")
        self._action = np.array([-1.0 if n in STILL_GAINS else 0.0 for n in names],
                                dtype=np.float32)

    def _act(self, obs: NDArray[np.float32], deterministic: bool) -> NDArray[np.float32]:
        if self._action is None:
            raise RuntimeError("StillAgent: call bind(env_config) before predict()")
        return np.broadcast_to(self._action, (obs.shape[0], self._action.size)).copy()

    def save(self, path: str | Path) -> Path:
        """Write the agent (its kind and name: it has no parameters) to ``path`` atomically;
        returns the path written."""
        return atomic_write_json(path, {"format": AGENT_FORMAT, "kind": self.kind,
                                        "name": self.name})

    @classmethod
    def load(cls, path: str | Path, name: str | None = None) -> StillAgent:
        """Read a still agent file written by :meth:`save`; ``name`` replaces the file's."""
        _, data = read_agent_json(path, cls.kind, "still agent file")
        return cls(name or data.get("name"))


class OracleAgent(Agent):
    """One static vector per scenario (an upper bound; module docstring).

    Args:
        vectors: scenario name -> ``(d,)`` normalised action in [-1, 1].
        action_names: the exposed parameters, in order.
        env_spec: the env the oracle was tuned for.
        data: the whole oracle file (keys, tuner settings), kept for staleness checks.
    """

    kind = "oracle"

    def __init__(self, vectors: dict[str, Any], action_names: tuple[str, ...],
                 name: str | None = None, env_spec: dict[str, Any] | None = None,
                 data: dict[str, Any] | None = None) -> None:
        super().__init__(name, tuple(action_names), env_spec)
        self.vectors = {}
        for n, v in vectors.items():
            a = np.asarray(v, dtype=np.float64).reshape(-1)
            if a.shape != (len(action_names),) or not np.isfinite(a).all() or \
                    (np.abs(a) > 1.0 + 1e-9).any():
                raise CheckpointError(f"oracle: the vector of scenario {n!r} must have "
                                      f"{len(action_names)} finite entries in [-1, 1]")
            self.vectors[n] = np.clip(a, -1.0, 1.0).astype(np.float32)
        self.data = dict(data or {})
        self._batch: NDArray[np.float32] | None = None

    def set_scenarios(self, names: Any) -> None:
        """Take the vector of each member's scenario ``names`` for the next episodes; a
        :class:`CheckpointError` naming the scenarios the oracle has no vector for."""
        missing = [n for n in names if n not in self.vectors]
        if missing:
            raise CheckpointError(
                f"oracle {self.name!r} has no vector for scenario(s) {missing[:5]}"
                f"{' ...' if len(missing) > 5 else ''} ({len(missing)} of {len(names)}); "
                f"build it for these scenarios with `washout-gym tune --oracle`")
        self._batch = np.stack([self.vectors[n] for n in names])

    def _act(self, obs: NDArray[np.float32], deterministic: bool) -> NDArray[np.float32]:
        if self._batch is None or self._batch.shape[0] != obs.shape[0]:
            raise RuntimeError("OracleAgent: call set_scenarios(names) with one scenario "
                               "per observation row before predict()")
        return self._batch.copy()

    def save(self, path: str | Path) -> Path:
        """Write the oracle file to ``path`` atomically: the data it was read with, updated with
        its name, action names, portable env spec and every scenario's vector; returns the path
        written."""
        data = dict(self.data)
        env = self.env_spec
        if env is not None:
            env = portable_env_spec(env, Path(path).parent)
        data.update({"format": ORACLE_FORMAT, "kind": self.kind, "name": self.name,
                     "action_names": list(self.action_names or ()), "env": env})
        scen = dict(data.get("scenarios", {}))
        for n, v in self.vectors.items():
            scen[n] = {**scen.get(n, {}), "action": [float(x) for x in v]}
        data["scenarios"] = scen
        return atomic_write_json(path, data)

    @classmethod
    def load(cls, path: str | Path, name: str | None = None, trust: bool = False
             ) -> OracleAgent:
        """Read an oracle file (``washout-gym tune --oracle``), its env spec's recorded hashes
        checked (``trust`` accepts a spec without them); a :class:`CheckpointError` naming the file
        when it is unreadable or lacks a field."""
        p, data = read_agent_json(path, cls.kind, "oracle file",
                                  " (expected 'kind': 'oracle', written by `washout-gym tune "
                                  "--oracle`)")
        env = verified_env_spec(data.get("env"), p.parent, str(p), trust)
        try:
            vectors = {n: real_array(e["action"], f"oracle file {show(p)}: scenario "
                                     f"{quote(n)} 'action'", CheckpointError, 1)
                       for n, e in data["scenarios"].items()}
            return cls(vectors, tuple(data["action_names"]), name=name or data.get("name"),
                       env_spec=env, data=data)
        except (KeyError, TypeError, AttributeError) as exc:
            raise CheckpointError(f"oracle file {str(p)!r} lacks a field: {exc}") from exc
