"""The reward (docs/physics.md §8.5): named terms, weighted by config, reported in ``info``.

    reward = - w_err * E                                   perceived cue error
             - w_env * (fraction of sim steps with an envelope / acceleration clip)
             - w_guard * (fraction of sim steps with a stroke-guard scale-back)
             - w_viol * (number of sim steps with a stroke violation)
             - w_act * mean((a_t - a_{t-1})²)                 action change

The three limit terms are multiplied by ``reward.limit_weight`` (default 1): their bracket is
the limit-use penalty of :mod:`washout_gym.envs.limits`, whose episode mean over agent steps is
that module's limit use L (:class:`~washout_gym.envs.limits.LimitPenalty`, the one definition
the tuner, the oracle and the context fit share).

MS_c is the interval's mean squared perceived error of channel c normalised by its threshold
(:mod:`washout_gym.envs.physics.metrics`) and MS = sum_c(w_c * MS_c) / sum_c(w_c). The error
term E depends on the reward's ``mode``:

* ``error`` (the default): ``E = MS``, dimensionless; 1 means "errors at threshold all the
  time". An episode's sum is -(steps) x its mean squared error: long, high-error episodes
  dominate a batch.
* ``shadow_log_ratio``: ``E = 0.5 log((MS + eps) / (MS_shadow + eps))``, the log of the ratio
  of the agent's RMS error to that of the shadow drive (:mod:`washout_gym.envs.shadow`: the
  reference drive, or a given parameter set, flown on the same scenario) over the same
  interval. Zero when the agent does as well as the shadow; every interval counts by its
  *relative* change, the evaluation's headline metric per interval (in the static variant,
  one interval is the whole scenario and -E is exactly the episode's log-ratio).
* ``shadow_relative``: ``E = (MS - MS_shadow) / (MS_shadow,episode + eps) / H``, the interval's
  share of the episode's change of mean squared error against the shadow's (H the episode's
  agent steps, MS_shadow,episode the shadow's mean over the whole episode): an episode's sum is
  -(MS_episode / MS_shadow,episode - 1), whatever its length.

``eps`` (``reward.epsilon``) keeps quiet intervals from dominating a ratio.

The terms are computed per member in the env's compiled step (:func:`reward_terms_1`, from
the interval's running sums), summed in the order of
:data:`REWARD_TERMS` as ``sum(terms)`` would, and reported as ``info["reward_<term>"]``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.config.env import REWARD_MODES, RewardWeights
from washout_gym.envs.physics.jit import Record, kernel, numpy_sum_row, struct

Array = NDArray[np.float64]

REWARD_TERMS = ("perceived_error", "envelope_hit", "guard_activation", "stroke_violation",
                "action_change")
"""The named terms, in the order they are summed and reported."""

# the error term's modes (module docstring), defined with the config that names them; the
# record's ``mode`` code is the index in this tuple

REWARD = struct([("perceived_error", np.float64), ("channel", np.float64, (6,)),
                 ("channel_total", np.float64), ("envelope_hit", np.float64),
                 ("guard_activation", np.float64), ("stroke_violation", np.float64),
                 ("action_change", np.float64), ("mode", np.int64), ("epsilon", np.float64)])
"""The reward weights as the compiled code takes them (record type; :class:`RewardWeights`):
``channel`` the channel weights w_c and ``channel_total`` their sum (1 if 0); ``mode`` the
index of the error term's mode in :data:`REWARD_MODES`, ``epsilon`` its eps."""


def reward_record(w: RewardWeights) -> np.ndarray:
    """``(1,)`` the :data:`REWARD` record of validated weights."""
    cw = np.asarray(w.channel_weights, dtype=np.float64)
    total = float(cw.sum())
    r = np.zeros(1, dtype=REWARD)
    r["perceived_error"], r["channel"] = w.perceived_error, cw
    r["channel_total"] = total if total > 0 else 1.0
    lw = w.limit_weight  # the limit-use penalty weight (envs/limits.py), 1 by default
    r["envelope_hit"], r["guard_activation"] = lw * w.envelope_hit, lw * w.guard_activation
    r["stroke_violation"], r["action_change"] = lw * w.stroke_violation, w.action_change
    r["mode"], r["epsilon"] = REWARD_MODES.index(w.mode), w.epsilon
    return r


@kernel()
def reward_terms_1(rm: Record, acc: Record, action: Array, prev: Array, d: int,
                   scratch: Array, out: Array, col: int, shadow: float, shadow_mean: float,
                   horizon: int) -> float:  # pragma: no cover - compiled
    """One member's terms of one interval (its running sums ``acc``, a
    :data:`~.physics.metrics.SUMS` record; actions ``action[:d]`` and ``prev[:d]`` before
    it) into ``out[col:col + 5]`` (:data:`REWARD_TERMS` order); returns the reward, their
    sum. ``shadow``: the shadow drive's summed weighted squared error over the interval's sim
    steps, ``shadow_mean`` its mean over the episode, ``horizon`` the episode's agent steps
    (the shadow modes). ``scratch`` ``(>= max(6, d),)``: work space.

    Sums are taken in numpy's order (:func:`~.physics.jit.numpy_sum_row`), so a member's
    reward is the same bit for bit at any batch size and as numpy computes it.
    """
    steps = max(acc.counts[0], 1.0)
    for c in range(6):
        scratch[c] = acc.sums[0, c] / steps * rm.channel[c]
    wsum = numpy_sum_row(scratch, 6)
    if rm.mode == 1:
        ms = wsum / rm.channel_total
        term = -rm.perceived_error * (0.5 * np.log((ms + rm.epsilon)
                                                   / (shadow / steps + rm.epsilon)))
    elif rm.mode == 2:
        ms = wsum / rm.channel_total
        term = -rm.perceived_error * ((ms - shadow / steps) / (shadow_mean + rm.epsilon)
                                      / max(horizon, 1))
    else:
        term = -rm.perceived_error * wsum / rm.channel_total
    terms = (term,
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
