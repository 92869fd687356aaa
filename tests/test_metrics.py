"""Fidelity metrics against hand-computable cases."""

from __future__ import annotations

import numpy as np
import pytest

from washout_gym.envs.physics.metrics import CHANNELS, FidelityAccumulator

THR = np.array([0.17, 0.17, 0.28, 0.05, 0.06, 0.045])


def _run(ac: np.ndarray, sim: np.ndarray, **kw) -> FidelityAccumulator:
    acc = FidelityAccumulator(ac.shape[0], THR)
    n = ac.shape[1]
    for k in range(n):
        acc.update(ac[:, k], sim[:, k], np.zeros(ac.shape[0]), np.zeros(ac.shape[0]),
                   np.zeros(ac.shape[0]), np.full(ac.shape[0], 0.5 - 0.01 * k), **kw)
    return acc


def test_rms_correlation_above_threshold_and_false_cues() -> None:
    rng = np.random.default_rng(1)
    ac = rng.normal(size=(2, 400, 6)) * THR
    sim = 0.5 * ac + 0.1 * THR
    sim[1] = -ac[1]  # member 1: everything reversed
    m = _run(ac, sim).summary()
    err = (sim - ac) / THR
    np.testing.assert_allclose(m.error_rms, np.sqrt((err ** 2).mean(axis=1)))
    np.testing.assert_allclose(m.perceived_error_rms, np.sqrt((err ** 2).mean(axis=(1, 2))))
    np.testing.assert_allclose(m.above_threshold, (np.abs(err) > 1).mean(axis=1))
    np.testing.assert_allclose(m.correlation[0], 1.0, atol=1e-9)
    np.testing.assert_allclose(m.correlation[1], -1.0, atol=1e-9)
    false = ((np.abs(sim) > THR) & (sim * ac < 0)).sum(axis=1)
    np.testing.assert_array_equal(m.false_cues, false)
    assert m.false_cues[1].sum() > 0
    assert m.min_margin[0] == pytest.approx(0.5 - 0.01 * 399)
    row = m.row(1)
    assert set(f"error_rms_{c}" for c in CHANNELS) <= set(row)


def test_constant_signal_has_zero_correlation_and_merge_adds() -> None:
    ac = np.ones((1, 10, 6))
    a = _run(ac, ac)
    m = a.summary()
    assert (m.correlation == 0.0).all()
    assert m.perceived_error_rms[0] == 0.0
    b = _run(ac, 2 * ac)
    a.merge(b)
    assert a.summary().steps[0] == 20


def test_active_mask_freezes_members() -> None:
    ac = np.random.default_rng(0).normal(size=(2, 5, 6))
    acc = FidelityAccumulator(2, THR)
    for k in range(5):
        acc.update(ac[:, k], 0 * ac[:, k], np.ones(2), np.zeros(2), np.zeros(2), np.zeros(2),
                   active=np.array([True, k < 2]))
    m = acc.summary()
    assert m.steps.tolist() == [5, 2]
    assert m.envelope_hits.tolist() == [5, 2]
