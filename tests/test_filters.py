"""Tests of the batched Tustin filters (physics/filters.py) against analytic transfer functions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from washout_gym.envs.physics.filters import (
    HighPass1,
    HighPass2,
    LowPass2,
    TransferFunction,
    TustinFilter,
    concat_channels,
    high_pass_1,
    high_pass_2,
    low_pass_2,
    pad_order,
)

DT = 0.01
W_TEST = np.array([0.1, 0.3, 1.0, 2.0, 5.0, 10.0])   # [rad/s]


def hp1_c(K: float, w: float, s: np.ndarray) -> np.ndarray:
    return K * s / (s + w)


def hp2_c(K: float, w: float, z: float, s: np.ndarray) -> np.ndarray:
    return K * s**2 / (s**2 + 2 * z * w * s + w**2)


def lp2_c(K: float, w: float, z: float, s: np.ndarray) -> np.ndarray:
    return K * w**2 / (s**2 + 2 * z * w * s + w**2)


CASES = [
    ("hp1", lambda: HighPass1(1, 1, DT, 0.5, 0.5), lambda s: hp1_c(0.5, 0.5, s)),
    ("hp2", lambda: HighPass2(1, 1, DT, 0.5, 1.0, 0.7), lambda s: hp2_c(0.5, 1.0, 0.7, s)),
    ("hp2_light", lambda: HighPass2(1, 1, DT, 1.0, 3.0, 0.2), lambda s: hp2_c(1.0, 3.0, 0.2, s)),
    ("lp2", lambda: LowPass2(1, 1, DT, 0.5, 1.0, 1.0), lambda s: lp2_c(0.5, 1.0, 1.0, s)),
    ("lp2_fast", lambda: LowPass2(1, 1, DT, 0.8, 5.0, 0.5), lambda s: lp2_c(0.8, 5.0, 0.5, s)),
]


def prewarp(w: np.ndarray) -> np.ndarray:
    """The continuous frequency that Tustin maps to discrete frequency w [rad/s]."""
    return 2.0 / DT * np.tan(w * DT / 2.0)


@pytest.mark.parametrize("name,make,hc", CASES, ids=[c[0] for c in CASES])
def test_discrete_response_matches_continuous(name, make, hc) -> None:
    f = make()
    hd = f.frequency_response(W_TEST)[0, 0]
    # Below 10 rad/s at dt = 0.01 s the Tustin response is the continuous one within 1 %.
    np.testing.assert_allclose(hd, hc(1j * W_TEST), rtol=1e-2, atol=1e-6)
    # And exactly the continuous one at the pre-warped frequency (the discretisation is Tustin).
    np.testing.assert_allclose(hd, hc(1j * prewarp(W_TEST)), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name,make,hc", CASES, ids=[c[0] for c in CASES])
def test_simulated_sinusoid_steady_state(name, make, hc) -> None:
    """Drive each batch member with its own sinusoid; fit gain and phase at steady state."""
    w = np.array([0.5, 2.0, 8.0])
    proto = make()
    f = TustinFilter(len(w), 1, proto.order, DT)
    f.bank.coef[:] = proto.bank.coef              # the prototype's coefficients, every member
    t = np.arange(6000) * DT
    u = np.sin(w[None, :] * t[:, None])                      # (T, B)
    y = np.array([f.step(u[k][:, None])[:, 0] for k in range(len(t))])
    keep = t > 30.0
    for i, wi in enumerate(w):
        X = np.column_stack([np.sin(wi * t[keep]), np.cos(wi * t[keep])])
        a, b = np.linalg.lstsq(X, y[keep, i], rcond=None)[0]
        np.testing.assert_allclose(a + 1j * b, hc(1j * wi), rtol=1e-2, atol=1e-4)


@pytest.mark.parametrize("make,dc", [
    (lambda: HighPass1(1, 1, DT, 0.7, 0.5), 0.0),
    (lambda: HighPass2(1, 1, DT, 0.7, 1.0, 0.7), 0.0),
    (lambda: LowPass2(1, 1, DT, 0.7, 1.0, 1.0), 0.7),
])
def test_dc_gain(make, dc) -> None:
    f = make()
    assert f.frequency_response([0.0])[0, 0, 0] == pytest.approx(dc, abs=1e-12)
    for _ in range(3000):
        y = f.step(np.full((1, 1), 2.0))
    assert y[0, 0] == pytest.approx(2.0 * dc, abs=1e-6)


coef = st.tuples(st.floats(0.1, 2.0), st.floats(0.1, 8.0), st.floats(0.2, 2.0))


@settings(max_examples=50, deadline=None)
@given(c1=coef, c2=coef, k=st.integers(1, 200), seed=st.integers(0, 2**31 - 1),
       kind=st.sampled_from(["hp1", "hp2", "lp2"]))
def test_coefficient_change_equals_fresh_filter_with_same_state(c1, c2, k, seed, kind) -> None:
    """After a change the output is that of a filter with the new coefficients and the same
    state: the change itself adds nothing."""
    def make(c):
        if kind == "hp1":
            return HighPass1(2, 3, DT, c[0], c[1])
        cls = HighPass2 if kind == "hp2" else LowPass2
        return cls(2, 3, DT, *c)

    def setc(f, c):
        if kind == "hp1":
            f.set_coefficients(c[0], c[1])
        else:
            f.set_coefficients(*c)

    rng = np.random.default_rng(seed)
    u = rng.normal(size=(k + 50, 2, 3))
    a = make(c1)
    for j in range(k):
        a.step(u[j])
    state, up = a.state, a.u_prev
    setc(a, c2)
    np.testing.assert_array_equal(a.state, state)            # the state carries over
    b = make(c2)
    b.set_state(state, up)
    for j in range(k, k + 50):
        np.testing.assert_allclose(a.step(u[j]), b.step(u[j]), rtol=1e-12, atol=1e-12)


def test_omega_change_at_rest_gives_no_transient() -> None:
    """Constant input (and, for the 2nd-order high-pass, a ramp): a change of omega or zeta
    leaves the filter at rest, because the states are physical."""
    hp = HighPass2(1, 2, DT, 0.5, 1.0, 0.7)
    lp = LowPass2(1, 2, DT, 0.5, 1.0, 1.0)
    h1 = HighPass1(1, 2, DT, 0.5, 0.5)
    t = np.arange(12000) * DT
    for k, tk in enumerate(t):
        u = np.array([[1.5, 0.3 * tk]])                      # constant, ramp
        if k == 8000:
            hp.set_coefficients(0.5, 3.0, 0.3)
            lp.set_coefficients(0.5, 0.2, 0.6)
            h1.set_coefficients(0.5, 2.0)
        yh, yl, y1 = hp.step(u), lp.step(u), h1.step(u)
        if k >= 7999:
            assert abs(yh[0, 0]) < 1e-9 and abs(yh[0, 1]) < 1e-6
            assert yl[0, 0] == pytest.approx(0.75, abs=1e-9)
            assert abs(y1[0, 0]) < 1e-9


def test_gain_change_rescales_output_at_once() -> None:
    f = HighPass2(1, 1, DT, 0.5, 1.0, 0.7)
    u = np.ones((1, 1))
    for _ in range(30):
        y = f.step(u)
    g = HighPass2(1, 1, DT, 1.5, 1.0, 0.7)
    g.set_state(f.state, f.u_prev)
    f.set_coefficients(1.5, 1.0, 0.7)
    y1 = f.step(u)
    assert y1[0, 0] == pytest.approx(g.step(u)[0, 0], rel=1e-14)
    assert y1[0, 0] == pytest.approx(3.0 * y[0, 0], rel=0.05)   # ~3x, minus one step's decay


def test_per_member_and_channel_coefficients_match_scalar_filters() -> None:
    rng = np.random.default_rng(1)
    K, w = rng.uniform(0.2, 1, (4, 3)), rng.uniform(0.2, 5, (4, 3))
    z = rng.uniform(0.3, 1.5, (4, 3))
    f = HighPass2(4, 3, DT, K, w, z)
    singles = [[HighPass2(1, 1, DT, K[i, j], w[i, j], z[i, j]) for j in range(3)]
               for i in range(4)]
    for _ in range(100):
        u = rng.normal(size=(4, 3))
        y = f.step(u)
        for i in range(4):
            for j in range(3):
                assert y[i, j] == pytest.approx(singles[i][j].step(u[i:i + 1, j:j + 1])[0, 0],
                                                rel=1e-12, abs=1e-14)


def test_set_coefficients_for_a_subset() -> None:
    f = LowPass2(3, 2, DT, 0.5, 1.0, 1.0)
    f.set_coefficients(0.9, 4.0, 0.5, idx=[1])
    hd = f.frequency_response([1.0])[:, :, 0]
    np.testing.assert_allclose(hd[0], lp2_c(0.5, 1.0, 1.0, 1j * prewarp(1.0)), rtol=1e-9)
    np.testing.assert_allclose(hd[1], lp2_c(0.9, 4.0, 0.5, 1j * prewarp(1.0)), rtol=1e-9)
    np.testing.assert_allclose(hd[2], hd[0], rtol=1e-14)


@pytest.mark.parametrize("idx", [[0, 2], np.array([True, False, True])])
def test_reset_idx_resets_only_those_members(idx) -> None:
    f = HighPass2(3, 2, DT, 0.5, 1.0, 0.7)
    ref = HighPass2(3, 2, DT, 0.5, 1.0, 0.7)
    rng = np.random.default_rng(2)
    for _ in range(20):
        u = rng.normal(size=(3, 2))
        f.step(u)
        ref.step(u)
    f.reset(idx)
    s = f.state
    assert np.all(s[[0, 2]] == 0.0) and np.all(f.u_prev[[0, 2]] == 0.0)
    np.testing.assert_array_equal(s[1], ref.state[1])


def test_reset_to_steady_state_for_constant_input() -> None:
    hp = HighPass2(2, 3, DT, 0.5, 1.0, 0.7)
    lp = LowPass2(2, 3, DT, 0.5, 1.0, 1.0)
    u0 = np.array([1.0, -2.0, 3.0])
    hp.reset(u0=u0)
    lp.reset(u0=u0)
    np.testing.assert_allclose(hp.state[..., 0], np.broadcast_to(u0, (2, 3)), atol=1e-12)
    for _ in range(5):
        np.testing.assert_allclose(hp.step(np.tile(u0, (2, 1))), 0.0, atol=1e-12)
        np.testing.assert_allclose(lp.step(np.tile(u0, (2, 1))), np.tile(0.5 * u0, (2, 1)),
                                   atol=1e-12)


def _canal_tf(tau_l: float) -> tuple[np.ndarray, np.ndarray]:
    ta, ts = 30.0, 0.1
    return (np.array([ta * tau_l, 0.0, 0.0]),
            np.polymul(np.polymul([ta, 1.0], [tau_l, 1.0]), [ts, 1.0]))


def test_transfer_function_matches_continuous() -> None:
    nums, dens = zip(*[_canal_tf(t) for t in (6.1, 5.3, 10.2)])
    f = TransferFunction(1, 3, DT, np.array(nums), np.array(dens))
    hd = f.frequency_response(W_TEST)[0]
    np.testing.assert_allclose(hd, f.continuous_response(W_TEST), rtol=1e-2)
    np.testing.assert_allclose(hd, f.continuous_response(prewarp(W_TEST)), rtol=1e-8)
    assert abs(f.frequency_response([0.0])[0, 0, 0]) < 1e-12                # DC gain 0


@pytest.mark.parametrize("split", [(1, 2), (2, 2), (2, 3)])
def test_transfer_function_step_path_equals_cascade(split) -> None:
    """Tustin of a product is the product of Tustins: an order-(n1+n2) TF stepped directly
    (explicit n = 3 path, einsum path for n > 3) equals the cascade of its factors."""
    rng = np.random.default_rng(3)
    dens = [np.poly(-rng.uniform(0.2, 5.0, n)) for n in split]
    nums = [rng.uniform(-1, 1, n + 1) for n in split]
    f1 = TransferFunction(2, 1, DT, nums[0], dens[0])
    f2 = TransferFunction(2, 1, DT, nums[1], dens[1])
    f = TransferFunction(2, 1, DT, np.polymul(*nums), np.polymul(*dens))
    for _ in range(300):
        u = rng.normal(size=(2, 1))
        np.testing.assert_allclose(f.step(u), f2.step(f1.step(u)), rtol=1e-8, atol=1e-10)


def test_bank_of_mixed_sections_equals_separate_filters() -> None:
    K = np.array([[0.5, 0.8]])
    bank = TustinFilter(1, 6, 2, DT)
    bank.set_continuous(concat_channels(high_pass_2(K, 1.0 + 0 * K, 0.7 + 0 * K),
                                        pad_order(high_pass_1(K, 0.5 + 0 * K), 2),
                                        low_pass_2(K, 2.0 + 0 * K, 1.0 + 0 * K)))
    parts = [HighPass2(1, 2, DT, K, 1.0, 0.7), HighPass1(1, 2, DT, K, 0.5),
             LowPass2(1, 2, DT, K, 2.0, 1.0)]
    rng = np.random.default_rng(4)
    for _ in range(200):
        u = rng.normal(size=(1, 6))
        y = bank.step(u)
        for i, p in enumerate(parts):
            np.testing.assert_allclose(y[:, 2 * i:2 * i + 2], p.step(u[:, 2 * i:2 * i + 2]),
                                       rtol=1e-12, atol=1e-14)


def test_bad_input_is_rejected() -> None:
    f = HighPass2(2, 3, DT)
    with pytest.raises(ValueError):
        f.step(np.zeros((3, 2)))
    with pytest.raises(ValueError):
        f.set_coefficients(1.0, -1.0, 0.7)
    with pytest.raises(ValueError):
        f.set_coefficients(np.nan, 1.0, 0.7)
    with pytest.raises(ValueError):
        f.set_coefficients(np.ones(4), 1.0, 0.7)
    with pytest.raises(ValueError):
        f.reset([5])
    with pytest.raises(ValueError):
        TransferFunction(1, 1, DT, [1.0, 0.0, 0.0], [1.0, 1.0])
