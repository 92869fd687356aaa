"""The motion-command action modes (residual and direct; docs/physics.md §8.8): the config,
a = 0 is the base drive bit for bit, the rate limits, the stroke under random commands, the
single env, the native vector env and the SB3 adapter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from washout_gym.envs.config import load_env_config
from washout_gym.envs.util.errors import ActionError, ConfigError
from washout_gym.envs.vector_env import WashoutTuningVectorEnv
from washout_gym.envs.washout_env import WashoutTuningEnv

SURGE = "steps-surge-s0"
AGGRESSIVE = ["fighter-go_around-s0", "fighter-turn-s0", "steps-heave-s1", "steps-surge-s0"]
RESIDUAL = {"mode": "residual", "translation_max_m": [0.5, 0.5, 0.3]}


def _env(motion: dict | None = None, names: list[str] | None = None, **kw) -> WashoutTuningEnv:
    if motion is not None:
        kw["motion_command"] = motion
    return WashoutTuningEnv(scenarios={"names": names or [SURGE]}, **kw)


def _traced_episode(env: WashoutTuningEnv, actions, scenario: str = SURGE,
                    steps: int | None = None) -> tuple[np.ndarray, np.ndarray, list]:
    """Every sim step's trace row, the observations and the infos of one episode."""
    rows: list[np.ndarray] = []

    def keep(sim) -> None:
        rows.append(sim.trace[0, :int(sim.steps[0])].copy())

    env.batch.add_observer(keep)
    obs, _ = env.reset(seed=0, options={"scenario": scenario})
    seen, infos = [obs], []
    done, t = False, 0
    while not done and (steps is None or t < steps):
        obs, _, term, trunc, info = env.step(actions(t))
        seen.append(obs)
        infos.append(info)
        done = term or trunc
        t += 1
    env.batch.remove_observer(keep)
    return np.concatenate(rows), np.array(seen), infos


def test_config_reads_defaults_and_refuses_bad_keys() -> None:
    cfg = load_env_config(motion_command={"mode": "residual"})
    mc = cfg.motion
    per = cfg.sim.perception
    # the default rate limit is the canal threshold of roll and pitch (configs/perception.yaml)
    assert mc.tilt_rate == pytest.approx(per.canal_threshold[:2], rel=1e-12)
    assert mc.names == ("residual_roll", "residual_pitch")
    assert cfg.action_size == len(cfg.action) + 2
    assert load_env_config(motion_command={"mode": "residual", "parameters": False}
                           ).action_size == 2
    cfg = load_env_config(motion_command=RESIDUAL)
    assert cfg.motion.translation_accel == pytest.approx(per.otolith_threshold, rel=1e-12)
    assert cfg.action_size == len(cfg.action) + 5
    assert load_env_config(motion_command={"mode": "direct"}).action_size == 6
    assert load_env_config().motion.mode == "none"
    for bad, words in (({"mode": "resid"}, "one of"),
                       ({"mode": "residual", "tilt_max": 3}, "unknown key"),
                       ({"mode": "residual", "tilt_max_deg": 90}, "tilt_max_deg"),
                       ({"mode": "residual", "tilt_rate_limit_deg_s": [3.0]}, "list of 2"),
                       ({"mode": "residual", "accel_scale": [1] * 6}, "only allowed"),
                       ({"mode": "direct", "tilt_max_deg": 5}, "only allowed"),
                       ({"mode": "direct", "parameters": True}, "only allowed"),
                       ({"mode": "residual", "translation_rate_limit_m_s": [1, 1, 1]},
                        "needs"),
                       ({"mode": "direct", "accel_scale": [1, 1, 1, 1, 1, -1]}, "accel_scale")):
        with pytest.raises(ConfigError, match=words):
            load_env_config(motion_command=bad)


@pytest.mark.parametrize("motion", [RESIDUAL, {**RESIDUAL, "parameters": False}])
def test_zero_residual_is_the_base_drive_bit_for_bit(motion: dict) -> None:
    base = _env()
    res = _env(motion)
    n_base, n_res = base.action_space.shape[0], res.action_space.shape[0]
    tr0, obs0, info0 = _traced_episode(base, lambda t: np.zeros(n_base, np.float32))
    tr1, obs1, info1 = _traced_episode(res, lambda t: np.zeros(n_res, np.float32))
    assert tr0.shape == tr1.shape and tr0.shape[0] > 100
    assert np.array_equal(tr0, tr1)            # same process, same code: exactly equal
    assert np.array_equal(obs0, obs1)
    assert [i["perceived_error_rms"] for i in info0] == [i["perceived_error_rms"]
                                                          for i in info1]


def test_zero_residual_with_parameter_actions_is_the_parameter_drive() -> None:
    base, res = _env(), _env(RESIDUAL)
    rng = np.random.default_rng(1)
    acts = rng.uniform(-1, 1, (400, base.action_space.shape[0])).astype(np.float32)
    tr0, _, _ = _traced_episode(base, lambda t: acts[t], steps=60)
    tr1, _, _ = _traced_episode(res, lambda t: np.concatenate([acts[t], np.zeros(5, np.float32)]),
                                steps=60)
    assert np.array_equal(tr0, tr1)


def test_residual_moves_the_cab_and_honours_the_rate_limits() -> None:
    env = _env({**RESIDUAL, "parameters": False})
    mc = env.cfg.motion
    dt_agent = env.cfg.decision_interval
    env.reset(seed=0, options={"scenario": SURGE})
    off, rate, pitch = [], [], []
    a = np.array([0.0, 1.0, -1.0, 0.0, 0.0], np.float32)   # pitch +tilt_max, x -0.5 m
    for t in range(120):
        if t == 80:
            a = np.zeros(5, np.float32)                      # take it back
        env.step(a)
        m = env.batch.core.state["motion"][0]
        off.append(m["offset"].copy())
        rate.append(m["rate"].copy())
        pitch.append(env.batch.core.base.pose[0, 4])
    off, rate = np.array(off), np.array(rate)
    d_tilt = np.abs(np.diff(off[:, 4]))
    assert d_tilt.max() <= mc.tilt_rate[1] * dt_agent * (1 + 1e-9)
    assert d_tilt.max() >= 0.99 * mc.tilt_rate[1] * dt_agent          # it does move at the limit
    assert off[79, 4] == pytest.approx(mc.tilt_max, rel=1e-12)        # reached the target
    assert off[-1, 4] == 0.0 and off[-1, 0] == 0.0                    # and is back exactly
    assert np.abs(rate[:, 0]).max() <= mc.translation_rate[0] * (1 + 1e-12)
    assert np.abs(np.diff(rate[:, 0])).max() <= mc.translation_accel[0] * dt_agent * (1 + 1e-9)
    assert off[79, 0] == pytest.approx(-0.5, rel=1e-12)
    # the cab follows the residual tilt (drift compensation centres on it)
    assert pitch[79] > 0.6 * mc.tilt_max


@pytest.mark.parametrize("motion", [{**RESIDUAL, "tilt_max_deg": 20.0,
                                     "translation_max_m": [2.0, 2.0, 1.0],
                                     "translation_rate_limit_m_s": [3.0, 3.0, 3.0],
                                     "translation_accel_limit_m_s2": [20.0, 20.0, 20.0],
                                     "tilt_rate_limit_deg_s": [60.0, 60.0]},
                                    {"mode": "direct"}])
def test_random_motion_commands_never_leave_the_stroke(motion: dict) -> None:
    venv = WashoutTuningVectorEnv(num_envs=len(AGGRESSIVE), scenarios={"names": AGGRESSIVE},
                                  motion_command=motion, max_episode_steps=150)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    for i, name in enumerate(AGGRESSIVE):
        venv.batch.reset_members(np.array([i]), [name])
    violations, guards, low = 0.0, 0.0, np.inf
    for _ in range(150):
        a = rng.choice([-1.0, 1.0], size=venv.action_space.shape).astype(np.float32)
        _, _, _, _, info = venv.step(a)
        violations += float(np.sum(info["stroke_violations"]))
        guards += float(np.sum(info["guard_activations"]))
        low = min(low, float(np.min(info["min_margin_m"])))
    assert violations == 0.0
    assert low >= -1e-9
    assert guards > 0          # the commands were aggressive enough to need the guard
    venv.close()


def test_nan_and_bad_actions_are_refused_with_the_entry_named() -> None:
    env = _env(RESIDUAL)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    a[-4] = np.nan
    with pytest.raises(ActionError, match="residual_pitch"):
        env.step(a)
    with pytest.raises(ActionError, match="residual_roll"):
        env.step(np.zeros(3, np.float32))
    d = _env({"mode": "direct"})
    d.reset(seed=0)
    with pytest.raises(ActionError, match="accel_yaw"):
        d.step(np.array([0, 0, 0, 0, 0, np.inf], np.float32))
    _, _, _, _, info = d.step(np.array([2, 0, 0, 0, 0, 0], np.float32))
    assert info["clipped_actions"] == 1


def test_direct_mode_replaces_the_washout_command() -> None:
    env = _env({"mode": "direct"})
    scale = env.batch.motion_actions.scales
    env.reset(seed=0, options={"scenario": SURGE})
    for _ in range(30):                              # a = 0 holds the cab at rest: no washout
        env.step(np.zeros(6, np.float32))
    assert np.abs(env.batch.core.base.pose).max() == 0.0
    a = np.zeros(6, np.float32)
    a[0] = 0.25                                      # x'' = 0.25 a_l for 0.5 s
    for _ in range(5):
        env.step(a)
    v = env.batch.core.base.velocity[0, 0]
    assert v == pytest.approx(0.25 * scale[0] * 0.5, rel=0.05)   # the servo lags by ~20 ms
    assert np.abs(env.batch.core.base.velocity[0, 1:]).max() == 0.0


def test_vector_env_and_sb3_adapter_match_the_single_env() -> None:
    from washout_gym.envs.sb3_vec_env import WashoutSB3VecEnv

    names = ["steps-surge-s0", "fighter-turn-s0", "sines-roll-s0"]
    n = 3
    venv = WashoutTuningVectorEnv(num_envs=n, scenarios={"names": names},
                                  motion_command=RESIDUAL, max_episode_steps=40)
    sb3 = WashoutSB3VecEnv(num_envs=n, scenarios={"names": names}, motion_command=RESIDUAL,
                           max_episode_steps=40)
    assert venv.single_action_space.shape == sb3.action_space.shape == \
        (len(venv.batch.cfg.action) + 5,)
    rng = np.random.default_rng(3)
    acts = rng.uniform(-1, 1, (40, n, venv.single_action_space.shape[0])).astype(np.float32)
    venv.reset(seed=0)
    sb3.seed(0)
    sb3.reset()
    for b, name in enumerate(names):
        venv.batch.reset_members(np.array([b]), [name])
        sb3.batch.reset_members(np.array([b]), [name])
    obs_v, obs_s = [], []
    for t in range(39):
        obs_v.append(venv.step(acts[t])[0])
        sb3.step_async(acts[t])
        obs_s.append(sb3.step_wait()[0])
    for b, name in enumerate(names):
        env = _env(RESIDUAL, names=names, max_episode_steps=40)
        env.reset(seed=0, options={"scenario": name})
        single = [env.step(acts[t, b])[0] for t in range(39)]
        assert np.array_equal(np.array(single), np.array(obs_v)[:, b])
        assert np.array_equal(np.array(single), np.array(obs_s)[:, b])
    assert math.isfinite(float(np.array(obs_v).sum()))
