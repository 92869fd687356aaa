"""The SPMS emulation as a whole (washout -> limiter -> servo -> guard): the invariants of
docs/physics.md §5, on random bounded aircraft input histories and random washout parameters."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from washout_gym.envs.config import PARAM_INDEX, SimConfig, load_washout
from washout_gym.envs.physics.core import MotionCueingCore, simulate
from washout_gym.envs.util.units import DEG, G0

SIM = SimConfig()
REF = load_washout()
B = 8
N = 600


def _inputs(seed: int, amp_f: float, amp_w: float, n: int = N, batch: int = B):
    """Band-limited random aircraft cues: sums of sines plus a step, per member and axis."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * SIM.dt
    freqs = rng.uniform(0.05, 6.0, (batch, 6, 4))
    phases = rng.uniform(0, 2 * np.pi, (batch, 6, 4))
    amps = rng.uniform(0, 1, (batch, 6, 4))
    sig = (amps[..., None] * np.sin(freqs[..., None] * t + phases[..., None])).sum(axis=2)
    step_at = rng.integers(0, n, (batch, 6))
    sig += rng.uniform(-1, 1, (batch, 6))[..., None] * (t[None, None] >= step_at[..., None]
                                                       * SIM.dt)
    sig /= np.abs(sig).max(axis=2, keepdims=True) + 1e-9
    sig = np.moveaxis(sig, 1, 2)  # (B, N, 6)
    f = amp_f * sig[..., :3]
    f[..., 2] -= G0
    w = amp_w * sig[..., 3:]
    return f, w


def _random_params(seed: int) -> np.ndarray:
    """Washout parameters drawn over the suggested action ranges (docs/physics.md §4)."""
    rng = np.random.default_rng(seed)
    p = np.broadcast_to(REF.vector(), (B, len(PARAM_INDEX))).copy()
    for ax in ("x", "y", "z", "roll", "pitch", "yaw"):
        p[:, PARAM_INDEX[f"gain_{ax}"]] = rng.uniform(0.1, 1.0, B)
        p[:, PARAM_INDEX[f"omega_{ax}"]] = np.exp(rng.uniform(np.log(0.1), np.log(5.0), B))
    p[:, PARAM_INDEX["gain_tilt"]] = rng.uniform(0.0, 1.0, B)
    p[:, PARAM_INDEX["omega_tilt"]] = np.exp(rng.uniform(np.log(0.1), np.log(5.0), B))
    p[:, PARAM_INDEX["tilt_rate_max"]] = rng.uniform(0.5, 6.0, B) * DEG
    return p


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), amp_f=st.floats(0.5, 8.0), amp_w=st.floats(0.05, 0.8),
       method=st.sampled_from(["exact", "seed"]))
def test_guard_on_keeps_every_leg_in_stroke_and_limits(seed: int, amp_f: float, amp_w: float,
                                                       method: str) -> None:
    sim = dataclasses.replace(SIM, limit_method=method, stroke_guard=True)
    core = MotionCueingCore(B, sim, _random_params(seed))
    f, w = _inputs(seed, amp_f, amp_w)
    res = simulate(core, f, w)
    g = sim.spms.geometry
    assert np.isfinite(res.pose).all() and np.isfinite(res.perceived_sim).all()
    assert (res.legs >= g.leg_min - 1e-9).all() and (res.legs <= g.leg_max + 1e-9).all()
    assert not res.violation.any()
    base = core.base
    assert (np.abs(res.velocity) <= base.v_l * (1 + 1e-9) + 1e-12).all()
    acc = np.diff(res.velocity, axis=1, prepend=0.0) / sim.dt
    # the servo only smooths the acceleration-limited command: except where the guard scaled a
    # step back (counted), the cab never accelerates beyond the limit (to one step's tolerance)
    ok = ~res.guard
    ok[:, 1:] &= ~res.guard[:, :-1]
    excess = np.abs(acc) - base.a_l * (1 + 1e-6)
    assert (excess[ok] <= 1e-9).all()


def test_guard_off_reports_how_often_each_method_lets_a_leg_out(capsys) -> None:
    counts = {}
    for method in ("exact", "seed"):
        sim = dataclasses.replace(SIM, limit_method=method, stroke_guard=False)
        core = MotionCueingCore(B, sim, _random_params(7))
        f, w = _inputs(7, 6.0, 0.6, n=800)
        res = simulate(core, f, w)
        assert np.isfinite(res.pose).all()
        counts[method] = int(res.violation.sum())
    with capsys.disabled():
        print(f"\n[report] guard off, {B}x800 steps of aggressive input: stroke-violation "
              f"steps exact={counts['exact']} seed={counts['seed']}")


def test_parameter_change_mid_run_has_no_jump_beyond_new_coefficients() -> None:
    f, w = _inputs(3, 2.0, 0.2, n=400, batch=1)
    p_new = _random_params(11)[:1]
    a = MotionCueingCore(1, SIM, REF)
    simulate(a, f[:, :200], w[:, :200])
    b = MotionCueingCore(1, SIM, REF)
    simulate(b, f[:, :200], w[:, :200])
    a.set_params(p_new)
    b.set_params(p_new)
    ra = simulate(a, f[:, 200:], w[:, 200:], reset=False)
    rb = simulate(b, f[:, 200:], w[:, 200:], reset=False)
    np.testing.assert_array_equal(ra.pose, rb.pose)
    # the pose is continuous across the change: its first step moves no more than the velocity
    # limit allows
    step0 = np.abs(ra.pose[0, 0] - simulate(MotionCueingCore(1, SIM, REF), f[:, :200],
                                            w[:, :200]).pose[0, -1])
    assert (step0 <= a.base.v_l * SIM.dt * (1 + 1e-9)).all()


def test_sustained_input_returns_cab_to_neutral() -> None:
    n = 6000  # 60 s of a sustained 0.1 g surge + a small sustained sway force
    f = np.zeros((1, n, 3))
    f[..., 0] = 0.1 * G0
    f[..., 1] = -0.05 * G0
    f[..., 2] = -G0
    core = MotionCueingCore(1, SIM, REF)
    res = simulate(core, f, np.zeros((1, n, 3)))
    assert np.abs(res.pose[0, -1, :3]).max() < 0.01  # m
    assert np.abs(res.velocity[0, -1]).max() < 1e-3
    # the sustained force is carried by residual tilt (nose up for +fx)
    tilt = core.washout.step(f[:, -1], np.zeros((1, 3)), core.base.pose).tilt
    assert tilt[0, 1] > 0
    assert res.pose[0, -1, 4] > 0
    assert not res.violation.any()


def test_fsaa_base_stays_inside_its_table1_limits() -> None:
    sim = dataclasses.replace(SIM, base="fsaa")
    core = MotionCueingCore(B, sim, load_washout("washout/reference_fsaa.yaml"))
    f, w = _inputs(5, 8.0, 0.8)
    res = simulate(core, f, w)
    assert (np.abs(res.pose) <= core.base.p_l + 1e-9).all()
    assert not res.violation.any()
    assert np.isnan(res.legs).all()


_BASE_COMPARED = ("pose", "velocity", "command", "step", "trig", "rotation", "legs_vec", "legs")


def _guard_both_ways():  # noqa: ANN202 - a compiled test helper
    """A compiled helper: for each member (a :data:`BASE` record at its start pose, with a
    step), the candidate pose's kinematics as the base step computes them, then the guard
    two ways on copies: ``_guard_stops`` (where it takes the case) and ``guard_1`` with the
    step taken and the kinematics recomputed. Returns which members the fast path took."""
    import numba

    from washout_gym.envs.physics.limiter import guard_1
    from washout_gym.envs.physics.motion_base import (
        _guard_stops,
        _take_step,
        pose_kinematics_1,
    )

    @numba.njit
    def run(m, start, fast, full):  # noqa: ANN001, ANN202
        took = np.zeros(start.shape[0], dtype=np.bool_)
        for b in range(start.shape[0]):
            for s in (fast[b], full[b]):
                s.pose0[:] = start[b].pose
                s.legs_vec0[:, :] = start[b].legs_vec
                s.trig0[:] = start[b].trig
                s.rotation0[:, :] = start[b].rotation
                s.legs0[:] = start[b].legs
                _take_step(m, s, False)
                pose_kinematics_1(m, s)
            took[b] = _guard_stops(m, fast[b])
            s = full[b]
            guard_1(s.pose0, s.step, s.legs_vec0, s.legs_vec, m.kinematics, m.guard_settings,
                    s.guard_scratch)
            _take_step(m, s, True)
            pose_kinematics_1(m, s)
        return took

    return run


def test_guard_fast_path_is_guard_1_bit_for_bit() -> None:
    """The stroke guard's common case (``_guard_stops``: a start pose at a stroke end, within
    the standoff, and a step heading out) gives what ``guard_1`` and the recomputed
    kinematics give, bit for bit, on random poses pushed to the stroke ends (some
    coordinates exactly 0 or -0.0) and steps out, sideways and in; where the case does not
    hold it changes nothing and says so."""
    from washout_gym.envs.physics.limiter import StrokeGuard
    from washout_gym.envs.physics.motion_base import SPMSEmulationBase

    rng = np.random.default_rng(7)
    n = 400
    base = SPMSEmulationBase(n, SIM)
    guard = StrokeGuard(base.hexapod, angle_limits=base.p_l[3:].copy())
    pose = rng.uniform(-0.5, 0.5, (n, 6)) * base.p_l
    pose = pose[base.hexapod.in_stroke(base.hexapod.leg_lengths(pose))]
    n = pose.shape[0]
    base = SPMSEmulationBase(n, SIM)
    push = rng.normal(size=(n, 6)) * np.r_[1.0, 1.0, 1.0, 0.3, 0.3, 0.3]
    scaled, act = guard.apply(pose, push)               # to the stroke end (or a limit)
    at_end = pose + scaled
    at_end[: n // 8, 1] = 0.0                           # exact zeros, both signs
    at_end[n // 8: n // 4, 5] = -0.0
    at_end = at_end[base.hexapod.in_stroke(base.hexapod.leg_lengths(at_end))]
    n = at_end.shape[0]
    base = SPMSEmulationBase(n, SIM)
    base.set_pose(at_end)
    kind = rng.integers(0, 3, n)                        # out, sideways, in
    direction = np.where(kind[:, None] == 0, push[:n], rng.normal(size=(n, 6)))
    direction[kind == 2] = -push[:n][kind == 2]
    step = 0.01 * direction * np.r_[1.0, 1.0, 1.0, 0.3, 0.3, 0.3]
    fast, full = base.state.copy(), base.state.copy()
    fast["step"], full["step"] = step, step
    took = _guard_both_ways()(base.model[0], base.state, fast, full)
    assert took.sum() >= n // 4, "the fast path should take the pushed-out cases"
    assert (~took).sum() >= n // 4
    for f in _BASE_COMPARED:
        a, b = fast[f][took], full[f][took]
        assert a.tobytes() == b.tobytes(), f"{f} differs where the fast path took the case"
    for f in ("velocity", "command"):                  # nothing changed where not taken
        assert fast[f][~took].tobytes() == base.state[f][~took].tobytes(), f
    assert fast["step"][~took].tobytes() == step[~took].tobytes()
    assert fast["pose"][~took].tobytes() == (at_end + step)[~took].tobytes()
    minus_zero = (at_end == 0.0) & np.signbit(at_end)
    assert minus_zero.any(axis=1).sum() > 0
    assert not took[minus_zero.any(axis=1)].any()


def test_limits_kept_after_a_guard_stop_are_the_pose_s_own() -> None:
    """Where the stroke guard stopped a step where it stood (``limits_kept``), the limits in
    the step record, which the next step reuses, are those the batch API predicts for the
    pose, bit for bit; setting a pose clears the flag."""
    from washout_gym.envs.physics.kernels import STEP

    sim = dataclasses.replace(SIM, threads=1)
    n_members, n = 32, 600
    core = MotionCueingCore(n_members, sim, np.tile(_random_params(5), (n_members // B, 1)))
    f, w = _inputs(3, 8.0, 1.2 * DEG * 60, n=n, batch=n_members)
    kept = 0
    for j in range(n):          # every sim step: a wrongly kept limit shows at once
        core.run(f[:, j:j + 1], w[:, j:j + 1])
        now = core.state["base"]["limits_kept"].copy()
        if now.any():
            neg, pos = core.base.position_limits()
            step = core.state["step"]
            assert step[:, STEP["limits_neg"]][now].tobytes() == neg[now].tobytes()
            assert step[:, STEP["limits_pos"]][now].tobytes() == pos[now].tobytes()
        kept += int(now.sum())
    assert kept >= 20, "the guard should stop some steps on this input"
    core.base.set_pose(core.base.pose.copy())
    assert not core.state["base"]["limits_kept"].any()
