"""The learners on the tuned-centred env: a tiny RecurrentPPO (sb3-contrib) run on the
residual-tilt env gives a checkpoint that loads without unpickling, whose agent carries its
LSTM state through an evaluation and resets it at an episode start; the config's LSTM keys are
validated; a TD3 checkpoint of several envs (a VectorizedActionNoise) loads as data."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from washout_gym.agents import load_agent
from washout_gym.envs.util.errors import ConfigError
from washout_gym.train.learning.training import read_train_config, train

ENV = {"config": "env/spms_tuned.yaml",
       "overrides": {"scenarios": {"names": ["steps-surge-s0", "pulses-roll-s0"]},
                     "decision_interval": 0.5, "max_episode_steps": 8,
                     "motion_command": {"mode": "residual"},
                     "reward": {"mode": "shadow_log_ratio", "epsilon": 0.01}}}


def tiny(out: Path, **kw: Any) -> dict[str, Any]:
    d = {"algo": "recurrent_ppo", "seed": 0, "total_timesteps": 64, "n_envs": 2, "env": ENV,
         "policy": {"net_arch": [8], "activation": "tanh", "lstm_hidden_size": 8,
                    "log_std_init": -2.0},
         "hyperparameters": {"n_steps": 16, "batch_size": 16, "n_epochs": 1},
         "normalize_reward": True,
         "evaluation": {"split": "validation", "every_steps": 32, "max_scenarios": 1,
                        "score": "headline"},
         "checkpoint_every_steps": 32, "output": str(out)}
    d.update(kw)
    return d


def test_tiny_recurrent_run_loads_and_keeps_its_state(tmp_path: Path) -> None:
    res = train(read_train_config(tiny(tmp_path / "run")), progress=False)
    assert res.num_timesteps >= 64 and not res.interrupted
    agent = load_agent(f"recurrent_ppo:{tmp_path / 'run'}")   # no trust needed: data only
    assert agent.action_names is not None and len(agent.action_names) == 15
    n_act = agent.model.action_space.shape[0]
    assert n_act == 17  # the 15 washout parameters, then the residual roll and pitch
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(3, agent.model.observation_space.shape[0])).astype(np.float32)
    a0, state = agent.predict(obs, None, episode_start=np.ones(3, dtype=bool))
    assert a0.shape == (3, n_act) and state is not None
    # the state carries: the same observation gives another action after a step ...
    a1, state1 = agent.predict(obs, state, episode_start=np.zeros(3, dtype=bool))
    assert not np.allclose(a0, a1)
    # ... and an episode start resets it (the first action again, to 1e-6)
    a2, _ = agent.predict(obs, state1, episode_start=np.ones(3, dtype=bool))
    np.testing.assert_allclose(a2, a0, rtol=0, atol=1e-6)
    # one observation (no batch axis) works too
    single, _ = agent.predict(obs[0], None, episode_start=np.ones(1, dtype=bool))
    np.testing.assert_allclose(single, a0[0], rtol=0, atol=1e-6)


def test_recurrent_config_keys_are_validated(tmp_path: Path) -> None:
    bad = tiny(tmp_path / "x")
    bad["policy"] = {**bad["policy"], "lstm_hidden_size": 0}
    with pytest.raises(ConfigError, match="lstm_hidden_size"):
        read_train_config(bad)
    bad["policy"] = {"shared_lstm": True}
    with pytest.raises(ConfigError, match="enable_critic_lstm"):
        read_train_config(bad)
    bad = tiny(tmp_path / "y")
    bad["policy"] = {**bad["policy"], "lstm_width": 8}
    with pytest.raises(ConfigError, match="unknown policy key"):
        read_train_config(bad)
    # a plain PPO config may not set the LSTM's keys
    with pytest.raises(ConfigError, match="unknown policy key"):
        read_train_config(tiny(tmp_path / "z", algo="ppo"))


def test_td3_with_several_envs_loads_as_data(tmp_path: Path) -> None:
    """TD3's exploration noise over several envs is pickled as a VectorizedActionNoise; it is
    rebuilt from its printed base noise (no --trust-checkpoint needed)."""
    cfg = tiny(tmp_path / "td3", algo="td3", total_timesteps=48,
               policy={"net_arch": [8], "activation": "relu"},
               hyperparameters={"learning_starts": 16, "batch_size": 8, "buffer_size": 200,
                                "action_noise_sigma": 0.1})
    train(read_train_config(cfg), progress=False)
    agent = load_agent(f"td3:{tmp_path / 'td3'}")
    noise = agent.model.action_noise
    assert type(noise).__name__ == "VectorizedActionNoise" and noise.n_envs == 2
    np.testing.assert_allclose(noise.base_noise._sigma, 0.1 * np.ones(17), rtol=1e-12)
