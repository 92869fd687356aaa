"""Tests of the FSAA classical washout (envs/physics/washout.py; docs/physics.md §4, seed
Figure 5)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from washout_gym.envs.config import PARAM_INDEX, PARAM_NAMES, load_washout
from washout_gym.envs.physics.frames import gravity_specific_force_body, rotation_matrix
from washout_gym.envs.physics.washout import FSAAWashout, body_to_s_cs
from washout_gym.envs.util.units import DEG, G0

DT = 0.01
REF = load_washout().vector()
REST_F = np.array([0.0, 0.0, -G0])


def run(wo: FSAAWashout, f: np.ndarray, w: np.ndarray, n: int, pose: np.ndarray | None = None):
    """Integrate the commands as an ideal, unlimited cab would: pose += velocity dt."""
    B = wo.batch
    pose = np.zeros((B, 6)) if pose is None else pose.copy()
    f = np.broadcast_to(f, (n, B, 3))
    w = np.broadcast_to(w, (n, B, 3))
    poses, vels, tilts, acc = [], [], [], []
    for k in range(n):
        c = wo.step(f[k], w[k], pose)
        pose = pose + c.velocity * DT
        poses.append(pose)
        vels.append(c.velocity)
        tilts.append(c.tilt)
        acc.append(c.accel_hp)
    return np.array(poses), np.array(vels), np.array(tilts), np.array(acc)


def random_params(rng: np.random.Generator, B: int) -> np.ndarray:
    p = np.tile(REF, (B, 1))
    for name in PARAM_NAMES:
        j = PARAM_INDEX[name]
        if name.startswith("gain"):
            p[:, j] = rng.uniform(0.1, 1.0, B)
        elif name.startswith("omega"):
            p[:, j] = np.exp(rng.uniform(np.log(0.1), np.log(5.0), B))
        elif name.startswith("zeta"):
            p[:, j] = rng.uniform(0.5, 1.2, B)
        elif name.startswith("kp"):
            p[:, j] = rng.uniform(0.05, 0.3, B)
    p[:, PARAM_INDEX["tilt_rate_max"]] = rng.uniform(0.5, 6.0, B) * DEG
    return p


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_rest_level_gives_exactly_zero_commands(seed) -> None:
    B = 3
    wo = FSAAWashout(B, DT, params=random_params(np.random.default_rng(seed), B))
    for _ in range(20):
        c = wo.step(np.tile(REST_F, (B, 1)), np.zeros((B, 3)), np.zeros((B, 6)))
        assert np.all(c.velocity == 0.0) and np.all(c.tilt == 0.0) and np.all(c.accel_hp == 0.0)


def test_sustained_surge_tilts_rate_limited_and_returns_to_neutral() -> None:
    a = 0.1 * G0
    wo = FSAAWashout(1, DT)
    f = np.array([[a, 0.0, -G0]])
    poses, vels, tilts, _ = run(wo, f, np.zeros((1, 3)), 15000)
    k_t = REF[PARAM_INDEX["gain_tilt"]]
    rmax = REF[PARAM_INDEX["tilt_rate_max"]]
    theta_target = np.arcsin(k_t * a / G0)
    # tilt: pitch only, converges to asin(K_t f / g), at no more than the rate limit
    assert tilts[-1, 0, 1] == pytest.approx(theta_target, rel=1e-9)
    np.testing.assert_array_equal(tilts[:, 0, 0], 0.0)
    tilt_rate = np.diff(np.concatenate([[0.0], tilts[:, 0, 1]])) / DT
    assert np.max(np.abs(tilt_rate)) <= rmax * (1 + 1e-12)
    assert np.max(tilts[:, 0, 1]) <= theta_target * (1 + 1e-12)        # no overshoot
    # the time to tilt is set by the rate limit: reached no earlier than target / rate
    k_reach = np.argmax(tilts[:, 0, 1] >= theta_target * (1 - 1e-9))
    assert k_reach * DT >= theta_target / rmax - DT
    # the cab pitch (integrated command) follows the tilt exactly: drift compensation leaves it
    np.testing.assert_allclose(poses[:, 0, 4], tilts[:, 0, 1], atol=1e-12)
    # translation: a surge excursion that washes out, velocity back to zero, cab back at neutral
    x = poses[:, 0, 0]
    assert 0.25 < x.max() < 0.5                 # physics.md §4: a 0.1 g step peaks near 1.35 ft
    assert abs(x[-1]) < 1e-4 and np.all(np.abs(vels[-1, 0, :3]) < 1e-5)
    assert np.all(np.abs(poses[-1, 0, [1, 3, 5]]) < 1e-9)   # nothing in sway, roll, yaw


def test_sustained_sway_tilts_roll_with_the_right_sign() -> None:
    """Accelerating to the right (f_y > 0) rolls the cab left: f_y = -g sin(phi) > 0."""
    wo = FSAAWashout(1, DT)
    f = np.array([[0.0, 0.1 * G0, -G0]])
    _, _, tilts, _ = run(wo, f, np.zeros((1, 3)), 3000)
    phi = tilts[-1, 0, 0]
    assert phi < 0 and tilts[-1, 0, 1] == 0.0
    f_cab = gravity_specific_force_body(np.array([[phi, 0.0, 0.0]]))
    assert f_cab[0, 1] == pytest.approx(REF[PARAM_INDEX["gain_tilt"]] * 0.1 * G0, rel=1e-9)


def test_coordination_sign_and_effect() -> None:
    """A quick nose-up pitch of the cab alone would feel like a forward push (+g sin theta);
    the coordination makes the cab accelerate aft so that the felt surge stays small at the
    onset, and (high-passed like any translational cue) it is washed out, so the cab's
    travel stays bounded."""
    wo = FSAAWashout(1, DT)
    n = 400
    w = np.zeros((n, 1, 3))
    w[:100, 0, 1] = 0.2                         # q = 0.2 rad/s for 1 s
    poses, vels, _, acc = run(wo, REST_F[None], w, n)
    theta = poses[:, 0, 4]
    assert theta.max() > 0.03
    k = int(np.argmax(theta))
    assert acc[k, 0, 0] < 0                     # a_hp,x -= g theta_hp: aft
    # Felt surge of the cab: f = T^T (a - g) with a from the commanded velocity (frame S).
    a_s = np.diff(vels[:, 0, :3], axis=0) / DT
    a_fixed = a_s * np.array([1.0, 1.0, -1.0])
    T = rotation_matrix(poses[1:, 0, 3:6])
    f_cab = np.einsum("bji,bj->bi", T, a_fixed - np.array([0.0, 0.0, G0]))
    uncompensated = G0 * np.sin(theta[1:])
    onset = slice(0, 50)                        # the first 0.5 s of the pitch
    assert np.max(np.abs(f_cab[onset, 0])) < 0.4 * np.max(np.abs(uncompensated[onset]))
    assert np.abs(poses[:, 0, 0]).max() < 0.5   # m: the compensation is washed out
    # roll: a right roll (p > 0) feels like a push to the left; coordination adds +g sin(phi)
    wo2 = FSAAWashout(1, DT)
    w2 = np.zeros((n, 1, 3))
    w2[:100, 0, 0] = 0.2
    poses2, _, _, acc2 = run(wo2, REST_F[None], w2, n)
    k2 = int(np.argmax(poses2[:, 0, 3]))
    assert poses2[k2, 0, 3] > 0.03 and acc2[k2, 0, 1] > 0


def test_heave_and_yaw_have_no_tilt_or_coordination() -> None:
    wo = FSAAWashout(1, DT)
    f = np.array([[0.0, 0.0, -G0 - 1.0]])       # accelerating upward (z down: a_z < 0)
    w = np.array([[0.0, 0.0, 0.1]])             # yaw rate
    poses, vels, tilts, acc = run(wo, f, w, 200)
    assert np.all(tilts == 0.0) and np.all(acc[:, 0, :2] == 0.0)
    assert vels[50, 0, 2] > 0                   # S is z up: the cab rises
    assert vels[50, 0, 5] > 0 and np.all(vels[:, 0, 3:5] == 0.0)


def test_body_to_s_matches_rotation_matrix() -> None:
    rng = np.random.default_rng(0)
    e = rng.uniform(-0.5, 0.5, (20, 3))
    v = rng.normal(size=(20, 3))
    c, s = np.cos(e), np.sin(e)
    out = np.array([body_to_s_cs(c[b, 0], s[b, 0], c[b, 1], s[b, 1], c[b, 2], s[b, 2], *v[b])
                    for b in range(20)])           # the compiled helper, called directly
    ref = np.einsum("bij,bj->bi", rotation_matrix(e), v) * np.array([1.0, 1.0, -1.0])
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-14)


def test_batch_members_are_independent() -> None:
    rng = np.random.default_rng(5)
    B, n = 4, 300
    p = random_params(rng, B)
    f = REST_F + rng.normal(scale=1.0, size=(n, B, 3))
    w = rng.normal(scale=0.1, size=(n, B, 3))
    poses, vels, tilts, acc = run(FSAAWashout(B, DT, params=p), f, w, n)
    for i in range(B):
        pi, vi, ti, ai = run(FSAAWashout(1, DT, params=p[i]), f[:, i:i + 1], w[:, i:i + 1], n)
        np.testing.assert_allclose(vels[:, i], vi[:, 0], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(tilts[:, i], ti[:, 0], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(acc[:, i], ai[:, 0], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("idx", [np.array([1]), np.array([False, True, False])])
def test_reset_idx_resets_only_those_members(idx) -> None:
    rng = np.random.default_rng(6)
    B = 3
    f = REST_F + rng.normal(size=(100, B, 3))
    w = rng.normal(scale=0.1, size=(100, B, 3))
    a, b = FSAAWashout(B, DT), FSAAWashout(B, DT)
    pose = np.zeros((B, 6))
    for k in range(50):
        a.step(f[k], w[k], pose)
        b.step(f[k], w[k], pose)
    a.reset(idx)
    fresh = FSAAWashout(1, DT)
    for k in range(50, 100):
        ca, cb = a.step(f[k], w[k], pose), b.step(f[k], w[k], pose)
        cf = fresh.step(f[k, 1:2], w[k, 1:2], pose[1:2])
        np.testing.assert_array_equal(ca.velocity[[0, 2]], cb.velocity[[0, 2]])
        np.testing.assert_allclose(ca.velocity[1], cf.velocity[0], rtol=1e-12, atol=1e-15)


def test_parameter_change_keeps_state_and_is_smooth() -> None:
    """At a steady surge the washout is at rest in its filters; changing omega and zeta there
    gives no jump, and changing the gain rescales only what the new gain implies."""
    wo = FSAAWashout(1, DT)
    f = np.array([[0.1 * G0, 0.0, -G0]])
    pose = np.zeros((1, 6))
    for _ in range(6000):
        c = wo.step(f, np.zeros((1, 3)), pose)
        pose = pose + c.velocity * DT
    v_before = c.velocity.copy()
    p = REF.copy()
    p[PARAM_INDEX["omega_x"]] = 3.0
    p[PARAM_INDEX["zeta_x"]] = 1.1
    p[PARAM_INDEX["omega_tilt"]] = 0.3
    wo.set_params(p)
    c = wo.step(f, np.zeros((1, 3)), pose)
    np.testing.assert_allclose(c.velocity, v_before, atol=1e-6)
    assert c.tilt[0, 1] == pytest.approx(np.arcsin(0.05), rel=1e-9)


def test_params_are_validated() -> None:
    wo = FSAAWashout(2, DT)
    bad = REF.copy()
    bad[PARAM_INDEX["omega_x"]] = 0.0
    with pytest.raises(ValueError, match="omega_x"):
        wo.set_params(bad)
    bad = REF.copy()
    bad[PARAM_INDEX["kp_yaw"]] = np.nan
    with pytest.raises(ValueError, match="kp_yaw"):
        wo.set_params(bad)
    with pytest.raises(ValueError):
        wo.set_params(REF[:-1])
    with pytest.raises(ValueError):
        wo.step(np.zeros((1, 3)), np.zeros((2, 3)), np.zeros((2, 6)))
    np.testing.assert_array_equal(wo.params, np.tile(REF, (2, 1)))    # unchanged on error
