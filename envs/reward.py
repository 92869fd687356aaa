"""The reward (SPEC section 8): named terms, weighted by config, reported in ``info``.

    reward = - w_err * sum_c(w_c * MS_c) / sum_c(w_c)     perceived cue error
             - w_env * (fraction of sim steps with an envelope / acceleration clip)
             - w_guard * (fraction of sim steps with a stroke-guard scale-back)
             - w_viol * (number of sim steps with a stroke violation)
             - w_act * mean((a_t - a_{t-1})²)                 action change

MS_c is the interval's mean squared perceived error of channel c normalised by its threshold
(:mod:`washout_gym.envs.physics.metrics`), so the first term is dimensionless and 1 means "errors at
threshold all the time".
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.config.env import RewardWeights
from washout_gym.envs.physics.metrics import FidelityMetrics

REWARD_TERMS = ("perceived_error", "envelope_hit", "guard_activation", "stroke_violation",
                "action_change")


def reward_terms(w: RewardWeights, mean_sq_error: NDArray[np.float64], m: FidelityMetrics,
                 prev_action: NDArray[np.float64], action: NDArray[np.float64]
                 ) -> dict[str, NDArray[np.float64]]:
    """The named terms ``(B,)`` of one interval (each <= 0; the reward is their sum)."""
    cw = np.asarray(w.channel_weights)
    total_w = cw.sum() if cw.sum() > 0 else 1.0
    steps = np.maximum(m.steps, 1.0)
    return {
        # an elementwise product and a row sum (not a matmul, whose BLAS summation order
        # depends on the batch size): a member's reward is the same bit for bit at any B
        "perceived_error": -w.perceived_error * (mean_sq_error * cw).sum(axis=1) / total_w,
        "envelope_hit": -w.envelope_hit * m.envelope_hits / steps,
        "guard_activation": -w.guard_activation * m.guard_activations / steps,
        "stroke_violation": -w.stroke_violation * m.stroke_violations,
        "action_change": -w.action_change * np.mean((action - prev_action) ** 2, axis=1),
    }
