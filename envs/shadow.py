"""The shadow drive: a fixed parameter set flown on the same scenarios as the agent, whose
perceived error the ``shadow_*`` rewards compare the agent's with (:mod:`washout_gym.envs.reward`;
docs/physics.md §8.5).

A fixed drive (constant washout parameters, every episode starting at rest at the scenario's
first sample, as every episode of the env does) is deterministic, so flying it "beside" the
agent in the same batch and flying it once per scenario beforehand give the same numbers: the
env does the latter. :func:`shadow_errors` runs each scenario of the bank whole through the
physics core (:func:`~washout_gym.envs.physics.core.simulate`, the env's own compiled chain and
configuration) and returns, per sim step (bank row), the shadow's channel-weighted squared
perceived error ``sum_c w_c e_c² / sum_c w_c`` with ``e_c`` the threshold-normalised perceived
error of channel c, the quantity whose interval mean is the agent's own ``perceived_error``
term.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from washout_gym.envs.config.sim import SimConfig

Array = NDArray[np.float64]

CHUNK_ROWS = 200_000
"""Scenarios are flown in batches of about this many member-steps (memory of the traces)."""


def shadow_errors(sim: SimConfig, params: Array, data: Array, offsets: ArrayLike,
                  lengths: ArrayLike, channel_weights: Sequence[float]) -> Array:
    """``(M,)`` the shadow drive's weighted squared perceived error per bank row.

    Args:
        sim: the env's sim config (physics, limits, guard, perception).
        params: ``(P,)`` the shadow's washout parameters (PARAM_NAMES order, SI).
        data: ``(M, 6)`` the scenario bank (f [m/s²], omega [rad/s]).
        offsets: each scenario's first row in ``data``.
        lengths: each scenario's length [sim steps].
        channel_weights: the reward's channel weights w_c (6).
    """
    from washout_gym.envs.physics.core import MotionCueingCore, simulate

    offsets = np.asarray(offsets, dtype=np.int64)
    lengths = np.asarray(lengths, dtype=np.int64)
    out = np.zeros(data.shape[0])
    w = np.asarray(channel_weights, dtype=np.float64)
    total = float(w.sum()) or 1.0
    order = np.argsort(np.asarray(lengths))          # similar lengths batched together
    i = 0
    while i < len(order):
        n_max = int(lengths[order[i]])
        j = i
        while j < len(order) and (j - i + 1) * max(n_max, int(lengths[order[j]])) <= CHUNK_ROWS:
            n_max = max(n_max, int(lengths[order[j]]))
            j += 1
        j = max(j, i + 1)
        group = order[i:j]
        n_max = int(max(lengths[k] for k in group))
        f = np.empty((len(group), n_max, 3))
        om = np.empty((len(group), n_max, 3))
        for m, k in enumerate(group):
            rows = data[int(offsets[k]):int(offsets[k]) + int(lengths[k])]
            f[m, :len(rows)], om[m, :len(rows)] = rows[:, :3], rows[:, 3:]
            f[m, len(rows):], om[m, len(rows):] = rows[-1, :3], rows[-1, 3:]   # hold the last
        core = MotionCueingCore(len(group), sim, params)
        res = simulate(core, f, om)
        e = (res.perceived_sim - res.perceived_ac) * (1.0 / core.thresholds)
        e2 = (e * e * w).sum(axis=2) / total
        for m, k in enumerate(group):
            n = int(lengths[k])
            out[int(offsets[k]):int(offsets[k]) + n] = e2[m, :n]
        i = j
    return out
