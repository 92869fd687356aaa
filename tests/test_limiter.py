"""Command limiting of the SPMS emulation (envs/physics/limiter.py; seed section 5, Appendix B)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from washout_gym.envs.config import SimConfig, load_fsaa, load_spms
from washout_gym.envs.physics.hexapod import Hexapod
from washout_gym.envs.physics.limiter import (
    GUARD_STANDOFF,
    StrokeGuard,
    acceleration_limit,
    lower_acceleration_limits,
    parabolic_knee,
    parabolic_velocity_limit,
)
from washout_gym.envs.util.units import FT

SPMS = load_spms()
FSAA = load_fsaa()
HEX = Hexapod.from_config(SPMS)
GUARD = StrokeGuard(HEX)
P_ABS, V_L, A_SPMS = SPMS.limits.arrays()
A_L = lower_acceleration_limits(SPMS.limits, FSAA.limits)
SEEDS = st.integers(0, 2**32 - 1)


def test_lower_acceleration_limits() -> None:
    np.testing.assert_allclose(A_L, np.minimum(A_SPMS, FSAA.limits.arrays()[2]))
    # With the provisional Table 1 only heave is set by the FSAA (10 < 12 ft/s²).
    np.testing.assert_allclose(A_L[2], 10.0 * FT)
    np.testing.assert_allclose(A_L[[0, 1, 3, 4, 5]], A_SPMS[[0, 1, 3, 4, 5]])


def test_knee_values() -> None:
    knee = parabolic_knee(P_ABS, V_L, A_L)
    # surge: 3.75 ft - (2 ft/s)² / (2 · 8 ft/s²) = 3.5 ft
    assert knee[0] == pytest.approx(3.5 * FT)
    # heave on the FSAA's 10 ft/s²: 3.33 - 4/20 = 3.13 ft
    assert knee[2] == pytest.approx(3.13 * FT)
    assert knee[3] == pytest.approx(0.38 - 0.35**2 / (2 * 0.87))


# --------------------------------------------------------------------------------------------
# Parabolic envelope (Appendix B)
# --------------------------------------------------------------------------------------------

finite = st.floats(-5.0, 5.0, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(x=finite, v=finite, pn=st.floats(-3.0, -0.01), pp=st.floats(0.01, 3.0),
       vl=st.floats(0.05, 2.0), al=st.floats(0.1, 5.0))
def test_parabolic_properties(x: float, v: float, pn: float, pp: float, vl: float,
                              al: float) -> None:
    out, hit = parabolic_velocity_limit(x, v, pn, pp, vl, al)
    out = float(out)
    assert abs(out) <= vl + 1e-15
    assert out * v >= 0.0 and abs(out) <= abs(v)          # same sign, never amplified
    assert bool(hit) == (out != v)
    if v > 0.0 and x >= pp:
        assert out == 0.0                                  # outward at/beyond the limit
    if v < 0.0 and x <= pn:
        assert out == 0.0
    if v > 0.0:
        assert out <= np.sqrt(2 * al * max(pp - x, 0.0)) + 1e-12
    else:
        assert -out <= np.sqrt(2 * al * max(x - pn, 0.0)) + 1e-12
    # inward, with the knees on their own sides of the centre: untouched up to v_l
    knee_p = pp - vl**2 / (2 * al)
    knee_n = pn + vl**2 / (2 * al)
    if knee_n <= 0.0 <= knee_p and x * v < 0.0 and pn <= x <= pp:
        assert out == pytest.approx(np.clip(v, -vl, vl), abs=0.0)


def test_parabolic_envelope_shape_and_knee_continuity() -> None:
    pp, pn, vl, al = 1.0, -0.8, 0.6, 2.0
    knee = pp - vl**2 / (2 * al)
    xs = np.linspace(-1.2, 1.2, 2401)
    big = np.full_like(xs, 10.0)
    vpos, _ = parabolic_velocity_limit(xs, big, pn, pp, vl, al)
    vneg, _ = parabolic_velocity_limit(xs, -big, pn, pp, vl, al)
    np.testing.assert_allclose(vpos[xs <= knee], vl)
    sel = (xs > knee) & (xs < pp)
    np.testing.assert_allclose(vpos[sel], np.sqrt(2 * al * (pp - xs[sel])))
    assert np.all(vpos[xs >= pp] == 0.0)
    assert np.all(vneg[xs <= pn] == 0.0)
    np.testing.assert_allclose(vneg[xs >= pn + vl**2 / (2 * al)], -vl)
    # continuity: no jump larger than the grid can explain
    assert np.max(np.abs(np.diff(vpos))) < 0.1
    eps = 1e-9
    a, _ = parabolic_velocity_limit(np.array([knee - eps, knee + eps]), 10.0, pn, pp, vl, al)
    assert abs(a[0] - a[1]) < 1e-4


def test_parabolic_uses_the_side_the_motion_heads_for_and_beyond_limit_moves_back() -> None:
    # asymmetric predicted limits: heading negative uses p_neg only
    v, hit = parabolic_velocity_limit(np.array([-0.5, -0.5]), np.array([-1.0, 1.0]),
                                      -0.55, 2.0, 1.0, 1.0)
    assert v[0] == pytest.approx(-np.sqrt(2 * 1.0 * 0.05))
    assert v[1] == 1.0 and hit.tolist() == [True, False]
    # a pose beyond its limit: outward 0, inward up to v_l
    v, hit = parabolic_velocity_limit(1.5, np.array([0.3, -0.3, -2.0]), -1.0, 1.0, 0.6, 2.0)
    np.testing.assert_allclose(v, [0.0, -0.3, -0.6])
    assert hit.tolist() == [True, False, True]


def test_parabolic_batched_shapes() -> None:
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (7, 6))
    v = rng.uniform(-1, 1, (7, 6))
    tneg, tpos = HEX.predict_limits(np.zeros((7, 6)))
    neg = np.concatenate([tneg, -np.broadcast_to(P_ABS[3:], (7, 3))], axis=1)
    pos = np.concatenate([tpos, np.broadcast_to(P_ABS[3:], (7, 3))], axis=1)
    out, hit = parabolic_velocity_limit(x, v, neg, pos, V_L, A_L)
    assert out.shape == hit.shape == (7, 6) and hit.dtype == bool


# --------------------------------------------------------------------------------------------
# Acceleration limit
# --------------------------------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(v=finite, vp=finite, al=st.floats(0.01, 10.0), dt=st.floats(1e-3, 0.1))
def test_acceleration_limit(v: float, vp: float, al: float, dt: float) -> None:
    out, hit = acceleration_limit(np.array([v]), np.array([vp]), al, dt)
    assert abs(out[0] - vp) <= al * dt * (1 + 1e-12) + 1e-15
    if abs(v - vp) <= al * dt * (1 - 1e-12):
        assert out[0] == v and not hit[0]                 # untouched, bit for bit
    elif abs(v - vp) > al * dt * (1 + 1e-12):
        assert hit[0] and out[0] == pytest.approx(vp + np.sign(v - vp) * al * dt)


# --------------------------------------------------------------------------------------------
# The limits a step uses and the stroke guard
# --------------------------------------------------------------------------------------------


def test_spms_limits_layout() -> None:
    """The SPMS base's limits: predicted translations (Table 2 closing), fixed angles."""
    from washout_gym.envs.physics.motion_base import SPMSEmulationBase

    pose = np.zeros((3, 6))
    pose[1, 2] = -0.5
    base = SPMSEmulationBase(3, SimConfig(limit_method="seed"))
    base.set_pose(pose)
    neg, pos = base.position_limits()
    tneg, tpos = HEX.predict_limits(pose, "seed")
    np.testing.assert_array_equal(neg[:, :3], tneg)
    np.testing.assert_array_equal(pos[:, :3], tpos)
    np.testing.assert_array_equal(neg[:, 3:], -np.broadcast_to(P_ABS[3:], (3, 3)))
    np.testing.assert_array_equal(pos[:, 3:], np.broadcast_to(P_ABS[3:], (3, 3)))


def _in_stroke_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    p = rng.uniform(-1, 1, (8 * n, 6)) * P_ABS
    return p[HEX.in_stroke(HEX.leg_lengths(p))][:n]


@settings(max_examples=50, deadline=None)
@given(SEEDS, st.floats(0.001, 0.3))
def test_guard_never_lets_a_leg_out_and_scales_minimally(seed: int, size: float) -> None:
    rng = np.random.default_rng(seed)
    pose = _in_stroke_poses(rng, 64)
    step = rng.normal(size=pose.shape) * size * np.r_[1, 1, 1, 0.3, 0.3, 0.3]
    scaled, act = GUARD.apply(pose, step)
    new = pose + scaled
    assert HEX.in_stroke(HEX.leg_lengths(new)).all()
    would = ~HEX.in_stroke(HEX.leg_lengths(pose + step))
    np.testing.assert_array_equal(act, would)
    np.testing.assert_array_equal(scaled[~act], step[~act])          # bit for bit
    if act.any():
        # alpha: the same fraction on every axis, in [0, 1)
        alpha = np.linalg.norm(scaled[act], axis=1) / np.linalg.norm(step[act], axis=1)
        assert np.all((alpha >= 0) & (alpha < 1))
        np.testing.assert_allclose(scaled[act], alpha[:, None] * step[act], atol=1e-15)
        # minimal: the guard stops on the boundary, no further inside than its standoff
        margin = HEX.margins(HEX.leg_lengths(new[act])).min(axis=1)
        assert (margin >= 0.0).all()
        assert (margin <= GUARD_STANDOFF * 1.01 + 1e-9).all()


def test_guard_with_small_sim_steps_closes_on_the_boundary() -> None:
    # drive a heave-down step of 1 cm across the L_min boundary: the guard stops on it
    pose = np.zeros((1, 6))
    neg, _ = HEX.leg_limits(pose, "exact")
    pose[0, 2] = neg[0, 2] + 0.004
    step = np.array([[0.0, 0.0, -0.01, 0.0, 0.0, 0.0]])
    scaled, act = GUARD.apply(pose, step)
    assert act[0]
    assert scaled[0, 2] == pytest.approx(-0.004, abs=2 * GUARD_STANDOFF)
    margin = HEX.margins(HEX.leg_lengths(pose + scaled)).min()
    assert 0.0 <= margin <= GUARD_STANDOFF * 1.01


def test_guard_from_outside_the_stroke() -> None:
    # documented fallback: a pose already outside moves only toward the interior
    pose = np.zeros((2, 6))
    pose[:, 2] = -1.2                              # legs too short
    step = np.array([[0, 0, 0.01, 0, 0, 0], [0, 0, -0.01, 0, 0, 0]], dtype=float)
    scaled, act = GUARD.apply(pose, step)
    assert act.all()
    np.testing.assert_array_equal(scaled[0], step[0])   # up: back toward the stroke
    np.testing.assert_array_equal(scaled[1], 0.0)       # down: further out, refused


def test_guard_no_activation_is_cheap_identity() -> None:
    pose = np.zeros((5, 6))
    step = np.full((5, 6), 1e-3)
    scaled, act = GUARD.apply(pose, step)
    assert scaled is step or np.array_equal(scaled, step)
    assert not act.any()
