"""The reward (docs/physics.md §8): named terms, weighted by config, reported in ``info``.

    reward = - w_err * sum_c(w_c * MS_c) / sum_c(w_c)     perceived cue error
             - w_env * (fraction of sim steps with an envelope / acceleration clip)
             - w_guard * (fraction of sim steps with a stroke-guard scale-back)
             - w_viol * (number of sim steps with a stroke violation)
             - w_act * mean((a_t - a_{t-1})²)                 action change

MS_c is the interval's mean squared perceived error of channel c normalised by its threshold
(:mod:`washout_gym.envs.physics.metrics`), so the first term is dimensionless and 1 means "errors
at threshold all the time". The terms are computed per member in the env's compiled step
(:func:`reward_terms_1`, from the interval's running sums), summed in the order of
:data:`REWARD_TERMS` as ``sum(terms)`` would, and reported as ``info["reward_<term>"]``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.config.env import RewardWeights
from washout_gym.envs.physics.jit import Record, kernel, numpy_sum_row, struct

Array = NDArray[np.float64]

REWARD_TERMS = ("perceived_error", "envelope_hit", "guard_activation", "stroke_violation",
                "action_change")
"""The named terms, in the order they are summed and reported."""

REWARD = struct([("perceived_error", np.float64), ("channel", np.float64, (6,)),
                 ("channel_total", np.float64), ("envelope_hit", np.float64),
                 ("guard_activation", np.float64), ("stroke_violation", np.float64),
                 ("action_change", np.float64)])
"""The reward weights as the compiled code takes them (record type; :class:`RewardWeights`):
``channel`` the channel weights w_c and ``channel_total`` their sum (1 if 0)."""


def reward_record(w: RewardWeights) -> np.ndarray:
    """``(1,)`` the :data:`REWARD` record of validated weights."""
    cw = np.asarray(w.channel_weights, dtype=np.float64)
    total = float(cw.sum())
    r = np.zeros(1, dtype=REWARD)
    r["perceived_error"], r["channel"] = w.perceived_error, cw
    r["channel_total"] = total if total > 0 else 1.0
    r["envelope_hit"], r["guard_activation"] = w.envelope_hit, w.guard_activation
    r["stroke_violation"], r["action_change"] = w.stroke_violation, w.action_change
    return r


@kernel()
def reward_terms_1(rm: Record, acc: Record, action: Array, prev: Array, d: int,
                   scratch: Array, out: Array, col: int) -> float:  # pragma: no cover
    """One member's terms of one interval (its running sums ``acc``, a
    :data:`~.physics.metrics.SUMS` record; actions ``action[:d]`` and ``prev[:d]`` before
    it) into ``out[col:col + 5]`` (:data:`REWARD_TERMS` order, each <= 0); returns the reward,
    their sum. ``scratch`` ``(>= max(6, d),)``: work space.

    Sums are taken in numpy's order (:func:`~.physics.jit.numpy_sum_row`), so a member's
    reward is the same bit for bit at any batch size and as numpy computes it.
    """
    steps = max(acc.counts[0], 1.0)
    for c in range(6):
        scratch[c] = acc.sums[0, c] / steps * rm.channel[c]
    terms = (-rm.perceived_error * numpy_sum_row(scratch, 6) / rm.channel_total,
             -rm.envelope_hit * acc.counts[1] / steps,
             -rm.guard_activation * acc.counts[2] / steps,
             -rm.stroke_violation * acc.counts[3])
    for j in range(d):
        e = action[j] - prev[j]
        scratch[j] = e * e
    change = -rm.action_change * (numpy_sum_row(scratch, d) / d)
    total = 0.0
    for i in range(4):
        out[col + i] = terms[i]
        total += terms[i]
    out[col + 4] = change
    return total + change
