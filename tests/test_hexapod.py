"""SPMS kinematics and position-limit prediction (physics/hexapod.py; seed eq. 9, Appendix A)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from washout_gym.envs.config import load_spms
from washout_gym.envs.physics.frames import rotation_matrix
from washout_gym.envs.physics.hexapod import Hexapod, _exit_general, _exit_lower, _exit_upper
from washout_gym.envs.util.units import FT

SPMS = load_spms()
HEX = Hexapod.from_config(SPMS)
P_ABS = np.array(SPMS.limits.position)          # (6,) [m, rad]
SEEDS = st.integers(0, 2**32 - 1)


def in_stroke_poses(rng: np.random.Generator, n: int, scale: float = 1.0) -> np.ndarray:
    """``n`` poses drawn uniformly within ``scale`` x Table 2 and kept if all legs are in
    stroke [m, rad; S frame]."""
    out = []
    count = 0
    while count < n:
        p = rng.uniform(-1.0, 1.0, (4 * n, 6)) * P_ABS * scale
        p = p[HEX.in_stroke(HEX.leg_lengths(p))]
        out.append(p)
        count += len(p)
    return np.concatenate(out)[:n]


def brute_force_travel(pose: np.ndarray, axis: int, sign: float, step: float = 1e-3,
                       reach: float = 4.0) -> float:
    """First coordinate [m, S frame] along ``axis`` (direction ``sign``) at which a leg leaves
    its stroke, by marching in ``step`` and bisecting; +-inf if none within ``reach``."""
    d = np.arange(1, int(reach / step) + 1) * step
    poses = np.repeat(pose[None, :], d.size, axis=0)
    poses[:, axis] += sign * d
    ok = HEX.in_stroke(HEX.leg_lengths(poses))
    if ok.all():
        return sign * np.inf
    i = int(np.argmin(ok))
    lo = d[i - 1] if i > 0 else 0.0
    hi = d[i]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        p = pose.copy()
        p[axis] += sign * mid
        if HEX.in_stroke(HEX.leg_lengths(p[None]))[0]:
            lo = mid
        else:
            hi = mid
    return pose[axis] + sign * 0.5 * (lo + hi)


# --------------------------------------------------------------------------------------------
# Inverse kinematics and known answers of the seed
# --------------------------------------------------------------------------------------------


def test_neutral_legs_are_10_60_ft_not_mid_stroke() -> None:
    legs_ft = HEX.neutral_leg_lengths() / FT
    np.testing.assert_allclose(legs_ft, 10.60, atol=0.01)
    mid_ft = (HEX.leg_min + HEX.leg_max) / 2 / FT
    assert mid_ft == pytest.approx(11.09, abs=1e-9)
    assert np.all(mid_ft - legs_ft > 0.48)          # the source inconsistency, kept


def test_leg_vectors_match_eq9_elementwise() -> None:
    rng = np.random.default_rng(3)
    pose = in_stroke_poses(rng, 20)
    l = HEX.leg_vectors(pose)
    T = rotation_matrix(pose[:, 3:])
    for b in range(len(pose)):
        R = np.array([pose[b, 0], pose[b, 1], -(pose[b, 2] + HEX.neutral_height)])
        for i in range(6):
            ref = T[b] @ HEX.upper[i] - HEX.lower[i] + R
            np.testing.assert_allclose(l[b, i], ref, atol=1e-14)


def test_heave_up_lengthens_every_leg() -> None:
    # S frame z is UP; the legs reach down to the base, so rising lengthens them (eq. 16).
    pose = np.zeros((2, 6))
    pose[1, 2] = 0.1
    L = HEX.leg_lengths(pose)
    assert np.all(L[1] > L[0])


def test_margins_and_in_stroke() -> None:
    L = np.array([[HEX.leg_min, HEX.leg_max, 3.0, 3.0, 3.0, 3.0],
                  [HEX.leg_min - 1e-9, 3.0, 3.0, 3.0, 3.0, 3.0]])
    m = HEX.margins(L)
    assert m[0, 0] == 0.0 and m[0, 1] == 0.0
    assert m[1, 0] < 0.0
    np.testing.assert_array_equal(HEX.in_stroke(L), [True, False])


@settings(max_examples=60, deadline=None)
@given(SEEDS)
def test_forward_kinematics_round_trip(seed: int) -> None:
    pose = in_stroke_poses(np.random.default_rng(seed), 16)
    back = HEX.forward_kinematics(HEX.leg_lengths(pose))
    np.testing.assert_allclose(back, pose, atol=1e-9)


# --------------------------------------------------------------------------------------------
# Position-limit prediction (Appendix A)
# --------------------------------------------------------------------------------------------


def test_neutral_limits_known_values() -> None:
    zero = np.zeros((1, 6))
    neg, pos = HEX.leg_limits(zero, "exact")
    # Symmetric geometry (Table 3 mirrors in y) gives symmetric sway travel.
    assert neg[0, 1] == pytest.approx(-pos[0, 1], abs=1e-12)
    # Heave: the legs start 0.49 ft short of mid-stroke, so down travel < up travel.
    assert -neg[0, 2] < pos[0, 2]
    for k in range(3):
        for sign, ref in ((-1.0, neg[0, k]), (1.0, pos[0, k])):
            assert brute_force_travel(zero[0], k, sign) == pytest.approx(ref, abs=1e-9)
    pneg, ppos = HEX.predict_limits(zero, "exact")
    np.testing.assert_allclose(pneg[0], np.maximum(neg[0], -P_ABS[:3]))
    np.testing.assert_allclose(ppos[0], np.minimum(pos[0], P_ABS[:3]))
    # Only heave-down is leg-limited at neutral; the rest is Table 2.
    assert pneg[0, 2] > -P_ABS[2]
    np.testing.assert_allclose(pneg[0, :2], -P_ABS[:2])
    np.testing.assert_allclose(ppos[0], P_ABS[:3])


@settings(max_examples=40, deadline=None)
@given(SEEDS)
def test_exact_leg_limits_match_line_search(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pose = in_stroke_poses(rng, 2)
    neg, pos = HEX.leg_limits(pose, "exact")
    for b in range(len(pose)):
        for k in range(3):
            assert brute_force_travel(pose[b], k, 1.0) == pytest.approx(pos[b, k], abs=1e-8)
            assert brute_force_travel(pose[b], k, -1.0) == pytest.approx(neg[b, k], abs=1e-8)


@settings(max_examples=50, deadline=None)
@given(SEEDS)
def test_just_inside_exact_limit_is_in_stroke_just_beyond_is_not(seed: int) -> None:
    pose = in_stroke_poses(np.random.default_rng(seed), 64)
    neg, pos = HEX.predict_limits(pose, "exact")
    lneg, lpos = HEX.leg_limits(pose, "exact")
    eps = 1e-7
    for k in range(3):
        for lim, leg, sign in ((pos, lpos, 1.0), (neg, lneg, -1.0)):
            inside = pose.copy()
            inside[:, k] = lim[:, k] - sign * eps
            ok = HEX.in_stroke(HEX.leg_lengths(inside))
            # travel from the pose: if it is already at/over Table 2 the "inside" point is
            # behind it, and still in stroke because the leg limit is further.
            assert ok.all()
            beyond = pose.copy()
            beyond[:, k] = lim[:, k] + sign * eps
            out = ~HEX.in_stroke(HEX.leg_lengths(beyond))
            at_table2 = np.abs(lim[:, k]) == P_ABS[k]
            assert np.all(out | at_table2)
            assert np.all(out[leg[:, k] * sign < P_ABS[k]])


@settings(max_examples=50, deadline=None)
@given(SEEDS)
def test_seed_never_predicts_less_travel_than_exact(seed: int) -> None:
    # The seed's candidates (longest leg vs L_max, shortest vs L_min) are a subset of the
    # exact method's, and the exact method is the true first exit: so seed >= exact.
    pose = in_stroke_poses(np.random.default_rng(seed), 256)
    for fn in (HEX.leg_limits, HEX.predict_limits):
        en, ep = fn(pose, "exact")
        sn, sp = fn(pose, "seed")
        assert np.all(sp >= ep) and np.all(sn <= en)


def test_seed_over_predicts_on_some_poses_measured() -> None:
    # Measured, not assumed: over random in-stroke poses the seed's prediction (Table 2
    # included) is sometimes beyond the exact one, and following it then leaves the stroke.
    pose = in_stroke_poses(np.random.default_rng(0), 4000)
    en, ep = HEX.predict_limits(pose, "exact")
    sn, sp = HEX.predict_limits(pose, "seed")
    over = (sp - ep > 1e-6) | (en - sn > 1e-6)
    assert over.any()
    b, k = np.argwhere(sp - ep > 1e-6)[0]
    p = pose[b].copy()
    p[k] = sp[b, k]
    assert not HEX.in_stroke(HEX.leg_lengths(p[None]))[0]


def test_seed_method_uses_longest_and_shortest_leg_only() -> None:
    # At neutral the mirrored legs tie; the seed method's argmax picks one of a pair, so its
    # sway travel is not symmetric although the geometry is (a property of the seed method).
    zero = np.zeros((1, 6))
    sn, sp = HEX.leg_limits(zero, "seed")
    en, ep = HEX.leg_limits(zero, "exact")
    assert sp[0, 0] > ep[0, 0]                    # surge+: the exact limit is another leg
    assert sn[0, 1] != pytest.approx(-sp[0, 1])


def test_predict_limits_is_batched_rowwise_and_finite() -> None:
    rng = np.random.default_rng(11)
    pose = np.concatenate([in_stroke_poses(rng, 30), rng.uniform(-3, 3, (10, 6))])
    for method in ("exact", "seed"):
        neg, pos = HEX.predict_limits(pose, method)
        assert neg.shape == pos.shape == (40, 3)
        assert np.all(np.isfinite(neg)) and np.all(np.isfinite(pos))
        for b in range(0, 40, 7):
            n1, p1 = HEX.predict_limits(pose[b:b + 1], method)
            np.testing.assert_allclose(n1[0], neg[b], atol=1e-12)
            np.testing.assert_allclose(p1[0], pos[b], atol=1e-12)
    with pytest.raises(ValueError):
        HEX.predict_limits(pose, "nope")


def test_pose_on_the_boundary_stops_only_outward() -> None:
    zero = np.zeros((1, 6))
    neg, _ = HEX.leg_limits(zero, "exact")
    p = zero.copy()
    p[0, 2] = neg[0, 2]                         # heave down onto L_min
    n2, p2 = HEX.leg_limits(p, "exact")
    assert n2[0, 2] == pytest.approx(p[0, 2], abs=1e-12)
    assert p2[0, 2] > p[0, 2] + 1.0


def test_pose_outside_stroke_blocks_further_outward_motion() -> None:
    p = np.zeros((1, 6))
    p[0, 2] = -1.2                               # legs far too short (heave down)
    L = HEX.leg_lengths(p)
    assert np.any(L < HEX.leg_min)
    neg, pos = HEX.leg_limits(p, "exact")
    assert neg[0, 2] == p[0, 2]                  # further down: stop here
    assert pos[0, 2] > p[0, 2]                   # up (back into the stroke): allowed


def test_fast_path_matches_general_root_rule() -> None:
    """Inside the stroke the limit prediction's cancellation-free roots (against L_max and
    L_min) are the general root rule's (the compiled scalar functions, called directly)."""
    rng = np.random.default_rng(5)
    for b, cx, cn in zip(rng.normal(size=2000), -rng.uniform(1e-6, 5.0, 2000),
                         rng.uniform(1e-6, 5.0, 2000)):
        fast = (*_exit_upper(b, cx), *_exit_lower(b, cn))
        general = (*_exit_general(b, cx, True), *_exit_general(b, cn, False))
        np.testing.assert_array_equal(np.isfinite(fast), np.isfinite(general))
        f, g = np.array(fast), np.array(general)
        np.testing.assert_allclose(f[np.isfinite(f)], g[np.isfinite(g)], rtol=1e-9, atol=1e-12)


def _leg_by_leg(pose: np.ndarray, l: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exact method's travel, leg by leg as the loop of leg_limits_1 computes it outside
    its lane path (the scalar exits, run in Python: the same IEEE operations)."""
    lmin2, lmax2 = HEX.kinematics["lmin2"][0], HEX.kinematics["lmax2"][0]
    neg, pos = np.empty((pose.shape[0], 3)), np.empty((pose.shape[0], 3))
    for b in range(pose.shape[0]):
        len2 = [l[b, i, 0] * l[b, i, 0] + l[b, i, 1] * l[b, i, 1] + l[b, i, 2] * l[b, i, 2]
                for i in range(6)]
        for k in range(3):
            sign = -1.0 if k == 2 else 1.0
            d_neg, d_pos = -np.inf, np.inf
            for i in range(6):
                nx, px = _exit_upper.py_func(sign * l[b, i, k], len2[i] - lmax2)
                d_neg, d_pos = max(d_neg, nx), min(d_pos, px)
                nn, pn = _exit_lower.py_func(sign * l[b, i, k], len2[i] - lmin2)
                d_neg, d_pos = max(d_neg, nn), min(d_pos, pn)
            neg[b, k], pos[b, k] = pose[b, k] + d_neg, pose[b, k] + d_pos
    return neg, pos


def test_the_lane_path_gives_the_leg_by_leg_limits_bit_for_bit() -> None:
    """Where every leg is inside its stroke, leg_limits_1 computes all 18 leg-axis exits in one
    vectorisable loop (_exact_exits_inside); it must give the leg-by-leg loop's limits bit for
    bit, on poses anywhere in the workspace, near the stroke ends and outside (where the loop
    itself runs)."""
    rng = np.random.default_rng(11)
    inside = in_stroke_poses(rng, 400)
    edge = in_stroke_poses(rng, 400, scale=1.6)         # many with a leg near an end
    wide = rng.uniform(-1.0, 1.0, (400, 6)) * P_ABS * 2.5   # many with a leg outside
    poses = np.concatenate([inside, edge, wide, np.zeros((1, 6))])
    l = HEX.leg_vectors(poses)
    neg, pos = HEX.leg_limits(poses, "exact", legs=l)
    rn, rp = _leg_by_leg(poses, l)
    np.testing.assert_array_equal(neg, rn)
    np.testing.assert_array_equal(pos, rp)
    outside = ~HEX.in_stroke(HEX.leg_lengths(poses))
    assert 50 < outside.sum() < len(poses) - 500        # both paths ran
