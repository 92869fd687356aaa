"""The physics core end to end: at rest nothing moves; batch members are independent."""

from __future__ import annotations

import numpy as np

from washout_gym.envs.config import SimConfig, load_washout
from washout_gym.envs.physics.core import MotionCueingCore, simulate
from washout_gym.envs.units import G0

SIM = SimConfig()


def test_level_rest_is_a_fixed_point() -> None:
    n = 300
    f = np.zeros((n, 3))
    f[:, 2] = -G0
    core = MotionCueingCore(2, SIM, load_washout())
    res = simulate(core, f, np.zeros((n, 3)))
    assert np.abs(res.pose).max() < 1e-12
    np.testing.assert_allclose(res.f_sim[0, -1], [0, 0, -G0], atol=1e-9)
    assert res.metrics.perceived_error_rms.max() < 1e-9
    assert not res.envelope_hit.any() and not res.guard.any()


def test_batch_members_are_independent() -> None:
    rng = np.random.default_rng(0)
    n = 400
    f = rng.normal(0, 1.0, (3, n, 3)).cumsum(axis=1) * 0.05
    f[..., 2] -= G0
    w = rng.normal(0, 0.02, (3, n, 3)).cumsum(axis=1) * 0.05
    big = simulate(MotionCueingCore(3, SIM, load_washout()), f, w)
    for i in range(3):
        one = simulate(MotionCueingCore(1, SIM, load_washout()), f[i:i + 1], w[i:i + 1])
        np.testing.assert_array_equal(big.pose[i], one.pose[0])
        np.testing.assert_array_equal(big.perceived_sim[i], one.perceived_sim[0])


def test_surge_pulse_gives_a_same_sign_onset_cue() -> None:
    n = 400
    f = np.zeros((1, n, 3))
    f[..., 2] = -G0
    f[0, 50:150, 0] = 0.2 * G0
    res = simulate(MotionCueingCore(1, SIM, load_washout()), f, np.zeros((1, n, 3)))
    assert res.f_sim[0, 60:70, 0].mean() > 0.1  # onset cue in the right direction [m/s²]
    assert res.metrics.correlation[0, 0] > 0.3
