"""The Gymnasium environment, its variants, the native vector env and the SB3 adapter."""

from __future__ import annotations

import dataclasses
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import washout_gym.envs  # noqa: F401 - registers the ids
from washout_gym.envs.config import PARAM_NAMES, load_washout
from washout_gym.envs.physics.core import MotionCueingCore, simulate
from washout_gym.envs.registration import ENV_IDS
from washout_gym.envs.scenarios import ScenarioLibrary
from washout_gym.envs.util.errors import ActionError, ConfigError, ScenarioError
from washout_gym.envs.vector_env import WashoutTuningVectorEnv
from washout_gym.envs.washout_env import WashoutTuningEnv


@pytest.fixture(scope="module")
def short_names() -> list[str]:
    """Two short training scenarios, to keep the tests quick."""
    lib = ScenarioLibrary.from_config()
    names = sorted(lib.names("train"), key=lambda n: lib.get(n).duration_s)
    return names[:2]


def _env(names: list[str], **kw) -> WashoutTuningEnv:
    return WashoutTuningEnv(scenarios={"names": names}, **kw)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_and_sb3_checkers_pass_with_warnings_as_errors(env_id: str,
                                                                 short_names: list[str]) -> None:
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    # the registered entry point and kwargs, with the env's internal 3 s horizon (which
    # gym.make would take for its own TimeLimit), keep the static variant (a whole scenario
    # per step) quick here
    spec = gym.spec(env_id.split(":", 1)[1])
    assert spec.entry_point == "washout_gym.envs.washout_env:WashoutTuningEnv"
    kw = {**spec.kwargs, "scenarios": {"names": short_names}, "max_episode_steps": 30}
    spec = dataclasses.replace(spec, kwargs=kw)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(spec)
        gym_check(env.unwrapped)
        env.close()
        env = gym.make(spec, render_mode="rgb_array")
        gym_check(env.unwrapped)
        frame = env.unwrapped.render()
        assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
        env.close()
        sb3_check(WashoutTuningEnv(**kw), warn=True)


def test_seeded_replay_is_bit_for_bit() -> None:
    def run(seed: int) -> list:
        env = WashoutTuningEnv()
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(123)
        out = [obs, info["scenario"]]
        for _ in range(40):
            obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, env.action_space.shape)
                                              .astype(np.float32))
            out += [obs, r, term, trunc]
            if term or trunc:
                break
        return out

    a, b = run(5), run(5)
    assert a[1] == b[1]
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_zero_action_is_the_reference_drive_through_the_core(short_names: list[str]) -> None:
    env = _env(short_names[:1])
    obs, info = env.reset(seed=0)
    name = info["scenario"]
    done = False
    rows = []
    while not done:
        obs, r, term, trunc, inf = env.step(np.zeros(env.action_space.shape, np.float32))
        rows.append(inf)
        done = term or trunc
    ep = inf["episode_metrics"]
    sc = ScenarioLibrary.from_config().get(name).resample(env.cfg.sim.dt)
    n = inf["time_s"] / env.cfg.sim.dt
    n = int(round(n))
    core = MotionCueingCore(1, env.cfg.sim, load_washout())
    res = simulate(core, sc.specific_force[None, :n], sc.angular_rate[None, :n])
    direct = res.metrics.row(0)
    for key in ("perceived_error_rms", "envelope_hits", "guard_activations",
                "stroke_violations", "min_margin", "error_rms_fx", "error_rms_q",
                "correlation_fx", "false_cues_p"):
        np.testing.assert_allclose(ep[key], direct[key], rtol=1e-12, atol=1e-12,
                                   err_msg=key)
    np.testing.assert_allclose(env.unwrapped.batch.core.base.pose[0], res.pose[0, -1],
                               rtol=0, atol=0)
    assert len(PARAM_NAMES) == env.batch.core.params.shape[1]
    np.testing.assert_array_equal(env.batch.core.params[0], load_washout().vector())


def test_vector_env_equals_independent_single_envs() -> None:
    N, seed = 3, 11
    venv = WashoutTuningVectorEnv(num_envs=N)
    singles = [WashoutTuningEnv() for _ in range(N)]
    vobs, _ = venv.reset(seed=seed)
    sobs = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(vobs, np.stack(sobs))
    rng = np.random.default_rng(0)
    pending = [False] * N
    for _ in range(60):
        a = rng.uniform(-1, 1, (N, venv.single_action_space.shape[0])).astype(np.float32)
        vo, vr, vt, vtr, _ = venv.step(a)
        for i, e in enumerate(singles):
            if pending[i]:
                o, _ = e.reset()
                r, t, tr = 0.0, False, False
                pending[i] = False
            else:
                o, r, t, tr, _ = e.step(a[i])
                pending[i] = t or tr
            np.testing.assert_array_equal(vo[i], o)
            assert vr[i] == r and vt[i] == t and vtr[i] == tr


def test_make_vec_uses_the_native_vector_entry_point() -> None:
    venv = gym.make_vec("washout_gym.envs:SPMSWashout-v0", num_envs=4,
                        vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, WashoutTuningVectorEnv)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (4, venv.single_observation_space.shape[0])
    obs, r, t, tr, info = venv.step(venv.action_space.sample())
    assert r.shape == (4,) and "perceived_error_rms" in info


def test_env_pickles_and_continues_identically(short_names: list[str]) -> None:
    env = _env(short_names)
    env.reset(seed=3)
    for _ in range(5):
        env.step(np.full(env.action_space.shape, 0.3, np.float32))
    clone = pickle.loads(pickle.dumps(env))
    a = np.full(env.action_space.shape, -0.2, np.float32)
    o1, r1, *_ = env.step(a)
    o2, r2, *_ = clone.step(a)
    np.testing.assert_array_equal(o1, o2)
    assert r1 == r2


def test_direct_construction_without_timelimit_truncates(short_names: list[str]) -> None:
    env = _env(short_names[:1])
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        steps += 1
        if term or trunc:
            break
        assert steps < 10_000
    assert trunc and not term
    assert steps == env.batch.horizon[0]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.action_space.sample())


def test_static_variant_is_one_step_per_episode(short_names: list[str]) -> None:
    env = WashoutTuningEnv("env/spms_static.yaml", scenarios={"names": short_names})
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert term and not trunc
    assert info["episode_metrics"]["episode_return"] == pytest.approx(r)
    steps = ScenarioLibrary.from_config().get(info["scenario"]).resample(0.01).t.size
    assert info["episode_metrics"]["steps"] == steps // 10 * 10


@pytest.mark.parametrize("bad, words", [
    (np.full(15, np.nan, np.float32), "non-finite"),
    (np.full(15, np.inf, np.float32), "non-finite"),
    (np.zeros(3, np.float32), "shape"),
    (np.zeros((15, 1), np.float32), "shape"),
    (np.array(["a"] * 15), "real numbers"),
    ("fast", "array of 15 floats"),
    (None, "array of 15 floats"),
    (np.zeros(15, dtype=complex), "real numbers"),
])
def test_bad_actions_raise_clear_errors(bad, words: str, short_names: list[str]) -> None:
    env = _env(short_names)
    env.reset(seed=0)
    with pytest.raises(ActionError, match=words):
        env.step(bad)


def test_out_of_range_actions_are_clipped_and_counted(short_names: list[str]) -> None:
    env = _env(short_names)
    env.reset(seed=0)
    a = np.zeros(15, np.float32)
    a[:4] = [3.0, -2.0, 1.5, 0.5]
    _, _, _, _, info = env.step(a)
    assert info["clipped_actions"] == 3
    env2 = _env(short_names)
    env2.reset(seed=0)
    a2 = np.clip(a, -1, 1)
    _, r2, _, _, info2 = env2.step(a2)
    assert info2["clipped_actions"] == 0
    assert info2["perceived_error_rms"] == info["perceived_error_rms"]


def test_bad_overrides_and_options() -> None:
    with pytest.raises(ConfigError, match="allowed"):
        WashoutTuningEnv(colour="red")
    with pytest.raises(ConfigError, match="sim.limit_method"):
        WashoutTuningEnv(sim={"limit_method": "guess"})
    with pytest.raises(ConfigError, match="decision_interval"):
        WashoutTuningEnv(decision_interval=0.015)
    with pytest.raises(ConfigError, match="action.omega_x"):
        WashoutTuningEnv(action={"omega_x": {"low": 2.0, "high": 5.0, "log": True}})
    with pytest.raises(ConfigError, match="render_mode"):
        WashoutTuningEnv(render_mode="ascii")
    env = WashoutTuningEnv()
    with pytest.raises(ScenarioError):
        env.reset(options={"scenario": "no-such-scenario"})
    with pytest.raises(ScenarioError, match="unknown reset option"):
        env.reset(options={"scenaro": "x"})


def test_info_has_every_named_reward_term(short_names: list[str]) -> None:
    env = _env(short_names)
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.zeros(15, np.float32))
    terms = [k for k in info if k.startswith("reward_")]
    assert set(terms) == {"reward_perceived_error", "reward_envelope_hit",
                          "reward_guard_activation", "reward_stroke_violation",
                          "reward_action_change"}
    assert r == pytest.approx(sum(info[k] for k in terms))
    for key in ("perceived_error_rms", "envelope_hits", "guard_activations",
                "stroke_violations", "false_cues", "min_margin_m"):
        assert key in info


def test_sb3_adapter_matches_the_vector_env_and_trains() -> None:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv

    from washout_gym.envs.sb3_vec_env import WashoutSB3VecEnv

    torch.set_num_threads(1)
    sb = WashoutSB3VecEnv(2)
    assert isinstance(sb, VecEnv)
    sb.seed(4)
    o1 = sb.reset()
    venv = WashoutTuningVectorEnv(num_envs=2)
    o2, _ = venv.reset(seed=4)
    np.testing.assert_array_equal(o1, o2)
    model = PPO("MlpPolicy", sb, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(64)
    assert model.num_timesteps == 64


def test_sb3_adapter_episode_ends_match_the_vector_env() -> None:
    """At an episode end the SB3 adapter returns the ended episode's last observation
    (``terminal_observation``) and metrics, and the restarted member's first observation: the
    vector env's observation of that step, its metrics then, and its observation of the next
    (autoreset) step, member for member."""
    from washout_gym.envs.sb3_vec_env import WashoutSB3VecEnv

    n = 3
    sb = WashoutSB3VecEnv(n, max_episode_steps=4)
    sb.seed(2)
    sb.reset()
    venv = WashoutTuningVectorEnv(num_envs=n, max_episode_steps=4)
    venv.reset(seed=2)
    rng = np.random.default_rng(3)
    ends = 0
    for _ in range(9):
        a = rng.uniform(-1, 1, (n, 15)).astype(np.float32)
        sb.step_async(a)
        obs, rew, dones, infos = sb.step_wait()
        v_obs, v_rew, term, trunc, _ = venv.step(a)
        np.testing.assert_array_equal(rew, v_rew.astype(np.float32))
        np.testing.assert_array_equal(dones, term | trunc)
        ended = np.flatnonzero(dones)
        metrics = [venv.batch.episode_metrics(int(i)) for i in ended]
        if ended.size:
            ends += ended.size
            v_next, *_ = venv.step(a)          # the vector env restarts them now
        for j, i in enumerate(ended):
            np.testing.assert_array_equal(infos[i]["terminal_observation"], v_obs[i])
            assert infos[i]["episode_metrics"] == metrics[j]
            np.testing.assert_array_equal(obs[i], v_next[i])
        for i in np.flatnonzero(~dones):
            np.testing.assert_array_equal(obs[i], v_obs[i])
            assert infos[i] == {}
        if ended.size:
            break
    assert ends == n


def test_observation_blocks_match_the_state_they_report(short_names: list[str]) -> None:
    env = _env(short_names)
    obs, _ = env.reset(seed=1)
    for _ in range(5):
        obs, *_ = env.step(np.full(15, 0.4, np.float32))
    b = env.batch
    base = b.core.base
    g = env.cfg.sim.spms.geometry
    legs = base.hexapod.leg_lengths(base.pose)
    margins = np.minimum(legs - g.leg_min, g.leg_max - legs)
    np.testing.assert_allclose(obs[24:30], margins[0] * 2.0 / (g.leg_max - g.leg_min),
                               rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(obs[12:18], np.clip(base.pose[0] / base.p_l, -10, 10),
                               rtol=1e-6, atol=1e-7)
    np.testing.assert_array_equal(obs[36:51], np.full(15, 0.4, np.float32))


def test_vector_env_is_the_same_at_any_thread_count_and_batch_size(short_names: list[str]
                                                                    ) -> None:
    """sim.threads spreads members over threads; results are those of one thread, and a
    member's are those of a smaller batch seeded alike (member i: seed + i)."""
    def run(n: int, threads: int) -> list:
        venv = WashoutTuningVectorEnv(num_envs=n, sim={"threads": threads},
                                      scenarios={"names": short_names})
        obs, _ = venv.reset(seed=3)
        rng = np.random.default_rng(8)
        out = [obs]
        for _ in range(25):
            a = rng.uniform(-1.1, 1.1, (64, 15)).astype(np.float32)[:n]
            obs, r, term, trunc, info = venv.step(a)
            out += [obs, r, term, trunc, info["perceived_error_rms"], info["min_margin_m"]]
        return out

    one, many, small = run(64, 1), run(64, 4), run(5, 1)
    for x, y, z in zip(one, many, small):
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(x[:5], z)
