"""The limit-use penalty: ONE definition of how much an episode uses the motion base's limits,
shared by the reward, the static tuner, the oracle, the context fit and any policy search
(docs/physics.md §8.5, §9.5).

The reward's limit-hit terms of one agent step (an interval of ``n`` sim steps) are
(:mod:`washout_gym.envs.reward`)::

    - limit_weight * (w_env * (envelope-hit sim steps) / n
                      + w_guard * (guarded sim steps) / n
                      + w_viol * (stroke-violation sim steps))

with ``w_env``, ``w_guard``, ``w_viol`` the reward's ``envelope_hit``, ``guard_activation`` and
``stroke_violation`` weights and ``limit_weight`` the reward's ``limit_weight`` (default 1).
An episode's **limit use** ``L`` is the mean over its agent steps of that bracket::

    L = (w_env * E + w_guard * G) / N + w_viol * V / H

E, G, V the episode's envelope-hit, guarded and stroke-violation sim steps (docs/physics.md
§5.9), N its sim steps and H its agent steps (1 in the static variant). L is dimensionless: a
weighted fraction of sim steps (0.02: as if the guard were active in 2 % of them). With the
default weights, one guarded sim step costs as much as ten envelope-hit ones; with the guard on
V is 0.

A consumer's **penalty** is ``limit_weight * L``: the reward subtracts it per agent step (its
episode mean), the tuner, the oracle and the context fit add it to the headline's log-ratio
(macro-averaged over families as the headline is), so ``limit_weight`` there is in
log-ratio per unit of L (1: a 1 % guarded share of the flight costs as much as 1 % more
perceived error). :class:`LimitPenalty` carries the weights; build it with
:meth:`LimitPenalty.of` from an env config's reward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.util.errors import ConfigError

Array = NDArray[np.float64]

LIMIT_WEIGHT_MAX = 1e6
"""The largest ``limit_weight`` a config may give (a bound against typos, not physics)."""


def check_limit_weight(value: Any, where: str) -> float:
    """``value`` as a finite float in [0, :data:`LIMIT_WEIGHT_MAX`], or a :class:`ConfigError`
    naming ``where`` (the key), the value and what is allowed."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(float(value)) and 0.0 <= float(value) <= LIMIT_WEIGHT_MAX
    if not ok:
        raise ConfigError(f"{where}: value {value!r} is not allowed; expected a number in "
                          f"[0, {LIMIT_WEIGHT_MAX:g}] (the limit-use penalty weight, "
                          f"log-ratio per unit of limit use; docs/physics.md §8.5)")
    return float(value)


@dataclass(frozen=True)
class LimitPenalty:
    """The limit-use penalty (module docstring).

    envelope_hit, guard_activation, stroke_violation: the reward's weights w_env [per fraction
    of sim steps], w_guard [per fraction of sim steps], w_viol [per sim step and agent step];
    weight: the consumer's ``limit_weight`` (the reward's, the tuner's, ...), multiplying L.
    """

    envelope_hit: float = 0.1
    guard_activation: float = 1.0
    stroke_violation: float = 20.0
    weight: float = 1.0

    def __post_init__(self) -> None:
        for key in ("envelope_hit", "guard_activation", "stroke_violation"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f"LimitPenalty.{key}: {v!r} is not allowed; expected a "
                                  f"finite number >= 0")
        check_limit_weight(self.weight, "LimitPenalty.weight")

    @classmethod
    def of(cls, reward: Any, weight: float | None = None) -> LimitPenalty:
        """The penalty of a :class:`~washout_gym.envs.config.env.RewardWeights` (an env
        config's ``reward``; or an :class:`~washout_gym.envs.config.env.EnvConfig`, whose
        reward is taken): its three limit weights, and ``weight`` (default: the reward's own
        ``limit_weight``)."""
        rw = getattr(reward, "reward", reward)
        return cls(float(rw.envelope_hit), float(rw.guard_activation),
                   float(rw.stroke_violation),
                   float(rw.limit_weight if weight is None else weight))

    def use(self, envelope_hits: Any, guard_activations: Any, stroke_violations: Any,
            sim_steps: Any, agent_steps: Any) -> Array:
        """L of each episode (module docstring), element-wise over arrays of its counts of
        sim steps with events, its sim steps and its agent steps (both floored at 1)."""
        n = np.maximum(np.asarray(sim_steps, dtype=np.float64), 1.0)
        h = np.maximum(np.asarray(agent_steps, dtype=np.float64), 1.0)
        return np.asarray((self.envelope_hit * np.asarray(envelope_hits, dtype=np.float64)
                           + self.guard_activation * np.asarray(guard_activations,
                                                                dtype=np.float64)) / n
                          + self.stroke_violation * np.asarray(stroke_violations,
                                                               dtype=np.float64) / h)

    def cost(self, envelope_hits: Any, guard_activations: Any, stroke_violations: Any,
             sim_steps: Any, agent_steps: Any) -> Array:
        """``weight * L`` (:meth:`use`): the penalty a consumer adds to its cost."""
        return self.weight * self.use(envelope_hits, guard_activations, stroke_violations,
                                      sim_steps, agent_steps)

    def use_of(self, stats: Any, substeps: int) -> Array:
        """:meth:`use` of episode metrics ``stats`` (a mapping with ``envelope_hits``,
        ``guard_activations``, ``stroke_violations`` and ``steps`` [sim steps], scalars or
        arrays: a result row, :meth:`EpisodeBatch.episode_metrics`, a scorer's stats), flown
        at ``substeps`` sim steps per agent step (the static variant: its whole episode)."""
        n = np.asarray(stats["steps"], dtype=np.float64)
        h = n / substeps if substeps > 0 else np.ones_like(n)
        return self.use(stats["envelope_hits"], stats["guard_activations"],
                        stats["stroke_violations"], n, np.floor(h))

    def cost_of(self, stats: Any, substeps: int) -> Array:
        """``weight *`` :meth:`use_of`."""
        return self.weight * self.use_of(stats, substeps)

    def to_dict(self) -> dict[str, float]:
        """The weights as a JSON-able mapping (for provenance)."""
        return {"envelope_hit": self.envelope_hit, "guard_activation": self.guard_activation,
                "stroke_violation": self.stroke_violation, "weight": self.weight}


def agent_substeps(cfg: Any) -> int:
    """Sim steps per agent step of an env config for :meth:`LimitPenalty.use_of`: 0 (one
    agent step per episode) in the static variant, else its ``substeps``."""
    return 0 if cfg.static else int(cfg.substeps)
