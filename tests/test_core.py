"""The physics core end to end: at rest nothing moves; batch members are independent."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from washout_gym.envs.config import SimConfig, load_washout
from washout_gym.envs.physics.core import MotionCueingCore, simulate
from washout_gym.envs.util.units import G0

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


@pytest.mark.parametrize("scheme", ["exact", "seed"])
def test_surge_pulse_gives_a_same_sign_onset_cue(scheme: str) -> None:
    n = 400
    f = np.zeros((1, n, 3))
    f[..., 2] = -G0
    f[0, 50:150, 0] = 0.2 * G0
    sim = dataclasses.replace(SIM, translational_scheme=scheme)
    res = simulate(MotionCueingCore(1, sim, load_washout()), f, np.zeros((1, n, 3)))
    assert res.f_sim[0, 60:70, 0].mean() > 0.1  # onset cue in the right direction [m/s²]
    # the exact scheme's translational channel also sees the residual tilt (the cab attitude
    # is in its transformation), so the two only add up where the high-pass stops: a smaller
    # total cue in this 1 s pulse than the seed's, where they overlap
    assert res.metrics.correlation[0, 0] > (0.2 if scheme == "exact" else 0.5)


def test_results_do_not_depend_on_threads_or_batch_size() -> None:
    """Members are independent and each is computed by the same sequential code."""
    import dataclasses

    rng = np.random.default_rng(4)
    B, n = 40, 300
    f = rng.normal(0, 1.0, (B, n, 3)).cumsum(axis=1) * 0.05
    f[..., 2] -= G0
    w = rng.normal(0, 0.02, (B, n, 3)).cumsum(axis=1) * 0.05
    runs = {}
    for th in (1, 3):
        core = MotionCueingCore(B, dataclasses.replace(SIM, threads=th), load_washout())
        runs[th] = simulate(core, f, w)
    small = simulate(MotionCueingCore(7, SIM, load_washout()), f[:7], w[:7])
    for name in ("pose", "velocity", "perceived_sim", "margins", "guard"):
        np.testing.assert_array_equal(getattr(runs[1], name), getattr(runs[3], name))
        np.testing.assert_array_equal(getattr(runs[1], name)[:7], getattr(small, name))
    np.testing.assert_array_equal(runs[1].metrics.error_rms, runs[3].metrics.error_rms)


def test_simulate_with_a_schedule_replays_an_episode_bit_for_bit() -> None:
    """The parameters an env episode used, given to simulate, give its time histories."""
    from washout_gym.envs.washout_env import WashoutTuningEnv

    env = WashoutTuningEnv(scenarios={"names": ["sines-roll-s0"]}, max_episode_steps=40)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    params, poses, done = [], [], False
    while not done:
        _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 15).astype(np.float32))
        params.append(env.batch.core.params[0].copy())
        poses.append(env.batch.core.base.pose[0].copy())
        done = term or trunc
    ep = env.batch.episode_metrics(0)
    sub = env.cfg.substeps
    n = len(params) * sub
    bank = env.batch.bank.rows("sines-roll-s0")[:n]
    core = MotionCueingCore(1, env.cfg.sim, env.cfg.reference)
    res = simulate(core, bank[None, :, :3], bank[None, :, 3:], params=np.array(params),
                   params_every=sub)
    np.testing.assert_array_equal(res.pose[0, sub - 1::sub], np.array(poses))
    np.testing.assert_array_equal(res.params[0, ::sub], np.array(params))
    m = res.metrics.row(0)
    for key in ("perceived_error_rms", "error_rms_q", "correlation_p", "min_margin",
                "envelope_hits", "false_cues_r"):
        assert m[key] == ep[key], key


def test_thread_count_from_config_and_environment(monkeypatch) -> None:
    import pytest

    from washout_gym.envs.config import load_env_config
    from washout_gym.envs.physics.jit import THREADS_ENV, cores, threads
    from washout_gym.envs.util.errors import ConfigError

    assert load_env_config(sim={"threads": 3}).sim.threads == 3
    for bad in (-1, 2.5, "all", 10**6):
        with pytest.raises(ConfigError, match="threads"):
            load_env_config(sim={"threads": bad})
    monkeypatch.delenv(THREADS_ENV, raising=False)
    assert threads(0) == cores() and threads(5) == 5
    monkeypatch.setenv(THREADS_ENV, "2")
    assert threads(0) == 2 and threads(1) == 1
    assert MotionCueingCore(1, load_env_config().sim, load_washout()).threads == 2
    monkeypatch.setenv(THREADS_ENV, "many")
    with pytest.raises(ValueError, match=THREADS_ENV):
        threads(0)


def test_default_threads_follow_the_measured_cost(monkeypatch) -> None:
    """sim.threads: 0 runs a large batch on one thread or on all by their measured cost (a
    fake clock here): the parallel form while it is clearly cheaper, the serial one when it
    is not, switching back when the load changes, and each probed now and then."""
    from washout_gym.envs.physics import jit

    monkeypatch.delenv(jit.THREADS_ENV, raising=False)
    monkeypatch.setattr(jit, "pool_size", lambda: 2)
    monkeypatch.setattr(jit, "cores", lambda: 2)
    now = [0.0]
    cost = {"serial": 1.0, "parallel": 0.5}
    ran: list[str] = []

    def serial() -> None:
        now[0] += cost["serial"]
        ran.append("serial")

    def parallel(n: int) -> None:
        assert n == 2
        now[0] += cost["parallel"]
        ran.append("parallel")

    monkeypatch.setattr(jit.numba, "set_num_threads", lambda n: None)
    r = jit.MemberRunner(0, clock=lambda: now[0])
    assert r.adaptive and r.threads == 2

    def calls(n: int) -> list[str]:
        ran.clear()
        for _ in range(n):
            r(serial, parallel, (), 256)
        return list(ran)

    got = calls(300)
    assert got[50:].count("parallel") > 240 and "serial" in got[50:]   # probed
    cost["parallel"] = 2.0            # another process took the second core
    got = calls(600)
    assert got[:10].count("parallel") <= 5            # noticed within a few calls
    assert got[-500:].count("serial") >= 490 and "parallel" in got[-500:]  # probed, rarely
    assert r.cost[1] > r.cost[0]
    cost["parallel"] = 0.5            # the core is free again
    got = calls(600)
    assert got[-300:].count("parallel") > 290
    cost["parallel"] = 0.97           # a tie goes to one thread
    got = calls(300)
    assert got[-200:].count("serial") >= 170     # probed often: the two are close
    n_calls = r.calls
    got = calls(0)
    ran.clear()
    r(serial, parallel, (), 16)       # too small a batch for two threads: never timed
    assert ran == ["serial"] and r.calls == n_calls
    fixed = jit.MemberRunner(2, clock=lambda: now[0])
    assert not fixed.adaptive
    ran.clear()
    for _ in range(40):
        fixed(serial, parallel, (), 256)
    assert ran == ["parallel"] * 40
    monkeypatch.setenv(jit.THREADS_ENV, "2")
    assert not jit.MemberRunner(0).adaptive


def _fake_runner(monkeypatch, cost_of):  # noqa: ANN001, ANN202 - test helper
    """An adaptive two-thread runner on a fake clock whose forms cost ``cost_of(form, k)``
    (``k``: that form's call count), and ``calls(n) -> (forms run, time spent)``."""
    from washout_gym.envs.physics import jit

    monkeypatch.delenv(jit.THREADS_ENV, raising=False)
    monkeypatch.setattr(jit, "pool_size", lambda: 2)
    monkeypatch.setattr(jit, "cores", lambda: 2)
    monkeypatch.setattr(jit.numba, "set_num_threads", lambda n: None)
    now = [0.0]
    count = {"serial": 0, "parallel": 0}
    ran: list[str] = []

    def run(form: str) -> None:
        now[0] += cost_of(form, count[form])
        count[form] += 1
        ran.append(form)

    r = jit.MemberRunner(0, clock=lambda: now[0])

    def calls(n: int) -> tuple[list[str], float]:
        ran.clear()
        t0 = now[0]
        for _ in range(n):
            r(lambda: run("serial"), lambda k: run("parallel"), (), 256)
        return list(ran), now[0] - t0

    return calls


def test_default_threads_ride_out_short_stalls(monkeypatch) -> None:
    """Free cores, but now and then a burst of three parallel calls stalls (another process
    took a time slice): the parallel form stays the choice (the previous median-of-5 rule
    went to one thread after each burst, for ~20 calls at twice the cost)."""
    def cost(form: str, k: int) -> float:
        if form == "serial":
            return 1.0
        return 1.5 if k % 40 in (20, 21, 22) else 0.5

    calls = _fake_runner(monkeypatch, cost)
    calls(100)
    got, spent = calls(2000)
    assert got.count("parallel") > 0.97 * len(got)
    best = 2000 * (37 * 0.5 + 3 * 1.5) / 40        # the parallel form all the time
    assert spent < 1.03 * best


def test_default_threads_ride_out_one_long_stall_of_the_host(monkeypatch) -> None:
    """Free cores (the parallel form 1.5x cheaper), and every 200 parallel calls the host
    stalls one of them 4.7x and the next two 2.4x (the pattern a log of the runner showed at
    N = 256 in this VM): the runner stays on threads (leaving out the window's most costly
    call; with the plain mean it ran 63 % of these calls in parallel)."""
    def cost(form: str, k: int) -> float:
        if form == "serial":
            return 1.5
        return {50: 4.7, 51: 2.4, 52: 2.3}.get(k % 200, 1.0)

    calls = _fake_runner(monkeypatch, cost)
    calls(100)
    got, spent = calls(4000)
    assert got.count("parallel") > 0.97 * len(got)
    best = 4000 * (197 * 1.0 + 4.7 + 2.4 + 2.3) / 200   # the parallel form all the time
    assert spent < 1.03 * best


def test_default_threads_beside_a_busy_process_lose_at_most_the_probes(monkeypatch) -> None:
    """Beside a busy process the parallel form stalls on every other call: its median looks
    as good as one thread, its mean (what throughput sees) is worse, and one thread it is,
    within 3 % of always one thread."""
    def cost(form: str, k: int) -> float:
        if form == "serial":
            return 1.0
        return 0.55 if k % 2 else 1.75

    calls = _fake_runner(monkeypatch, cost)
    calls(100)
    got, spent = calls(2000)
    assert got.count("serial") > 0.85 * len(got)
    assert spent < 1.03 * 2000 * 1.0



def test_default_threads_do_not_flip_on_a_tie(monkeypatch) -> None:
    """Two forms that cost the same within their noise (beside a busy process): one thread,
    and the probes of the other grow rare (they confirm the choice) instead of one call in
    8 and a choice that flips with the noise."""
    def cost(form: str, k: int) -> float:
        if form == "serial":
            return (0.9, 1.1, 1.0)[k % 3]
        return (0.8, 1.3, 1.05)[k % 3]

    calls = _fake_runner(monkeypatch, cost)
    calls(200)
    got, _ = calls(2000)
    assert got.count("parallel") < 0.03 * len(got)


@pytest.mark.parametrize(("given", "want"), [
    ({}, {"OMP_WAIT_POLICY": "PASSIVE", "GOMP_SPINCOUNT": "10000"}),
    ({"OMP_WAIT_POLICY": "ACTIVE"}, {"OMP_WAIT_POLICY": "ACTIVE", "GOMP_SPINCOUNT": None}),
    ({"GOMP_SPINCOUNT": "0"}, {"OMP_WAIT_POLICY": "PASSIVE", "GOMP_SPINCOUNT": "0"})])
def test_the_openmp_wait_is_short_polling_unless_the_user_chose(given: dict[str, str],
                                                                 want: dict[str, str | None]
                                                                 ) -> None:
    """Importing the package sets a passive wait with a short poll (jit.SPIN_COUNT) before
    OpenMP loads, and leaves a wait policy or spin count the user set as it is."""
    import json
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    env.update(given)
    code = ("import json, os, washout_gym.envs.physics.jit as j; "
            "print(json.dumps({k: os.environ.get(k) for k in ('OMP_WAIT_POLICY', "
            "'GOMP_SPINCOUNT')})); print(j.SPIN_COUNT)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert json.loads(out[0]) == want
    assert out[1] == "10000"
