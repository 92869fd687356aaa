"""Tests of the vestibular models (envs/physics/perception.py; docs/physics.md §6)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from washout_gym.envs.config import load_perception
from washout_gym.envs.physics.perception import VestibularModel
from washout_gym.envs.util.units import DEG, G0

DT = 0.01
CFG = load_perception()
REST_F = np.array([0.0, 0.0, -G0])


def canal_c(tau_l: float, s: np.ndarray) -> np.ndarray:
    ta, ts = CFG.canal_tau_a, CFG.canal_tau_s
    return ta * tau_l * s**2 / ((1 + ta * s) * (1 + tau_l * s) * (1 + ts * s))


def otolith_c(s: np.ndarray) -> np.ndarray:
    return (CFG.otolith_gain * (1 + CFG.otolith_tau_a * s)
            / ((1 + CFG.otolith_tau_l * s) * (1 + CFG.otolith_tau_s * s)))


def test_thresholds_from_config() -> None:
    vm = VestibularModel(CFG, 2, DT)
    np.testing.assert_allclose(vm.thresholds, [0.17, 0.17, 0.28, 3.0 * DEG, 3.6 * DEG,
                                               2.6 * DEG])
    assert vm.thresholds.shape == (6,)


def test_frequency_responses_match_the_models() -> None:
    vm = VestibularModel(CFG, 1, DT)
    w = np.array([0.05, 0.2, 1.0, 3.0, 10.0])
    hc = vm.canal.frequency_response(w)[0]
    for i, tau_l in enumerate(CFG.canal_tau_l):
        np.testing.assert_allclose(hc[i], canal_c(tau_l, 1j * w), rtol=1e-2)
    ho = vm.otolith.frequency_response(w)[0]
    for i in range(3):
        np.testing.assert_allclose(ho[i], otolith_c(1j * w), rtol=1e-2)
    assert abs(vm.canal.frequency_response([0.0])[0, 0, 0]) < 1e-12          # canal DC: 0
    assert vm.otolith.frequency_response([0.0])[0, 0, 0].real == pytest.approx(
        CFG.otolith_gain, rel=1e-12)                                          # otolith DC: K


def test_canal_step_response_adapts() -> None:
    """A sustained rotation is felt at its onset, then fades (cupula τ_L, adaptation τ_a)."""
    vm = VestibularModel(CFG, 1, DT)
    rate = np.array([[0.2, 0.2, 0.2]])
    out = np.array([vm.step(REST_F[None], rate)[1][0] for _ in range(12000)])   # 120 s
    t = (np.arange(12000) + 1) * DT
    for i in range(3):
        y = out[:, i] / 0.2
        assert 0.8 < y.max() < 1.0 and t[np.argmax(y)] < 1.0
        assert abs(y[-1]) < 0.1 * y.max()
        assert np.all(np.abs(y[t > 3 * 30.0]) < 0.15)
    # yaw (longest tau_L) decays slowest
    k = np.searchsorted(t, 10.0)
    assert out[k, 2] > out[k, 0] > out[k, 1]


def test_otolith_dc_gain_and_rest_start() -> None:
    vm = VestibularModel(CFG, 1, DT)
    # reset puts the otoliths at rest: no start-up transient at rest and level
    for _ in range(10):
        f_hat, w_hat = vm.step(REST_F[None], np.zeros((1, 3)))
        np.testing.assert_allclose(f_hat[0], CFG.otolith_gain * REST_F, atol=1e-12)
        np.testing.assert_array_equal(w_hat, 0.0)
    f = np.array([[1.0, -2.0, -G0 + 0.5]])
    for _ in range(8000):
        f_hat, _ = vm.step(f, np.zeros((1, 3)))
    np.testing.assert_allclose(f_hat[0], CFG.otolith_gain * f[0], rtol=1e-6)


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_gravity_removed_option_differs_by_a_constant(seed) -> None:
    """Linear model, initialised at rest: feeding f + (0, 0, g) shifts the perceived force by
    exactly K (0, 0, g) and leaves the perceived sim-minus-aircraft difference unchanged."""
    rng = np.random.default_rng(seed)
    a = VestibularModel(CFG, 2, DT)
    b = VestibularModel(CFG, 2, DT, remove_gravity=True)
    for _ in range(50):
        f = REST_F + rng.normal(size=(2, 3))
        w = rng.normal(scale=0.1, size=(2, 3))
        fa, wa = a.step(f, w)
        fb, wb = b.step(f, w)
        np.testing.assert_allclose(fa - fb, np.tile(CFG.otolith_gain * REST_F, (2, 1)),
                                   atol=1e-9)
        np.testing.assert_array_equal(wa, wb)


def test_reset_idx_and_batch_independence() -> None:
    rng = np.random.default_rng(3)
    vm = VestibularModel(CFG, 3, DT)
    single = VestibularModel(CFG, 1, DT)
    f = REST_F + rng.normal(size=(200, 3, 3))
    w = rng.normal(scale=0.1, size=(200, 3, 3))
    for k in range(100):
        vm.step(f[k], w[k])
    vm.reset(np.array([False, True, False]))
    ref = VestibularModel(CFG, 3, DT)
    for k in range(100):
        ref.step(f[k], w[k])
    for k in range(100, 200):
        fh, wh = vm.step(f[k], w[k])
        fr, wr = ref.step(f[k], w[k])
        fs, ws = single.step(f[k, 1:2], w[k, 1:2])
        np.testing.assert_array_equal(fh[[0, 2]], fr[[0, 2]])
        np.testing.assert_allclose(fh[1], fs[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(wh[1], ws[0], rtol=1e-12, atol=1e-14)
