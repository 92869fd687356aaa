"""An exposed washout parameter of the action, as data: its range and the map from [-1, 1].

An env config's ``action:`` mapping (docs/physics.md §8) exposes some of the washout parameters,
each an :class:`ActionParameter`; :mod:`washout_gym.envs.action` builds the batched map and the
action space from them. This module is configuration: it imports nothing of the env.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MAX_ACTIONS", "ActionParameter"]

MAX_ACTIONS = 25
"""At most this many exposed parameters (the length of the parameter vector)."""


@dataclass(frozen=True)
class ActionParameter:
    """One exposed washout parameter: a in [-1, 1] maps to [low, high] around the reference
    value (a = 0), piecewise linearly, in log space when ``log``. Units of the parameter."""

    name: str
    low: float
    high: float
    log: bool
    reference: float

    def ends(self) -> tuple[float, float, float]:
        """``(low, reference, high)`` in the mapping's space (their logarithms if ``log``)."""
        if self.log:
            return math.log(self.low), math.log(self.reference), math.log(self.high)
        return self.low, self.reference, self.high

    def to_value(self, a: np.ndarray) -> np.ndarray:
        """Actions ``a`` in [-1, 1] -> parameter values [the parameter's unit]."""
        lo, ref, hi = self.ends()
        v = ref + np.where(a < 0.0, a * (ref - lo), a * (hi - ref))
        return np.exp(v) if self.log else v

    def to_action(self, value: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_value` (for showing parameters as normalised numbers)."""
        f = np.log if self.log else (lambda x: x)
        lo, ref, hi = f(self.low), f(self.reference), f(self.high)
        v = f(np.asarray(value, dtype=np.float64))
        neg = (v - ref) / (ref - lo) if ref > lo else np.zeros_like(v)
        pos = (v - ref) / (hi - ref) if hi > ref else np.zeros_like(v)
        return np.where(v < ref, neg, pos)
