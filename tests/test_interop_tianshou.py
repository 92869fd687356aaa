"""Tianshou 2: a ``DummyVectorEnv`` of the registered id collects a short rollout and a tiny
PPO run trains on it. Needs the ``[tianshou]`` extra."""

from __future__ import annotations

import numpy as np
import pytest

# Tianshou's GAE and buffer helpers are numba functions whose first compile costs ~15 s. No
# NUMBA_DISABLE_JIT here: washout-gym's own kernels import numba first, and numba re-reads that
# variable at every compile, so setting it after the import breaks every later compile.

pytest.importorskip("tianshou", reason="Tianshou is not installed: pip install -e '.[tianshou]'")

import gymnasium as gym  # noqa: E402
import torch  # noqa: E402
from tianshou.env import DummyVectorEnv  # noqa: E402

ENV_ID = "washout_gym.envs:SPMSWashout-v0"
TINY = {"scenarios": {"names": ["steps-surge-s0", "pulses-roll-s0"]}, "max_episode_steps": 8}


def make_envs(n: int = 2) -> DummyVectorEnv:
    envs = DummyVectorEnv([lambda: gym.make(ENV_ID, **TINY) for _ in range(n)])
    envs.seed(0)
    return envs


def make_ppo(envs: DummyVectorEnv):  # noqa: ANN201 - tianshou.algorithm.PPO
    from tianshou.algorithm import PPO
    from tianshou.algorithm.modelfree.reinforce import ProbabilisticActorPolicy
    from tianshou.algorithm.optim import AdamOptimizerFactory
    from tianshou.utils.net.common import Net
    from tianshou.utils.net.continuous import ContinuousActorProbabilistic, ContinuousCritic
    from torch.distributions import Independent, Normal

    obs_space, act_space = envs.observation_space[0], envs.action_space[0]
    actor = ContinuousActorProbabilistic(
        preprocess_net=Net(state_shape=obs_space.shape, hidden_sizes=[16, 16],
                           activation=torch.nn.Tanh),
        action_shape=act_space.shape, unbounded=True)
    critic = ContinuousCritic(preprocess_net=Net(state_shape=obs_space.shape,
                                                 hidden_sizes=[16, 16],
                                                 activation=torch.nn.Tanh))

    def dist(loc_scale: tuple[torch.Tensor, torch.Tensor]) -> Independent:
        loc, scale = loc_scale
        return Independent(Normal(loc, scale), 1)

    # the env clips out-of-range actions itself (and counts them); tianshou clips too
    policy = ProbabilisticActorPolicy(actor=actor, dist_fn=dist, action_space=act_space,
                                      observation_space=obs_space, action_scaling=False,
                                      action_bound_method="clip")
    return PPO(policy=policy, critic=critic, optim=AdamOptimizerFactory(lr=3e-4))


def test_vector_env_rollout() -> None:
    envs = make_envs(2)
    obs, info = envs.reset()
    assert obs.shape == (2, 87) and obs.dtype == np.float32
    ends = 0
    for _ in range(10):
        act = np.stack([envs.action_space[0].sample() for _ in range(2)])
        obs, rew, term, trunc, info = envs.step(act)
        assert np.isfinite(obs).all() and np.isfinite(rew).all()
        assert all(i["stroke_violations"] == 0 for i in info)
        ends += int((term | trunc).sum())
        for j in np.flatnonzero(term | trunc):  # tianshou vector envs do not autoreset
            envs.reset(j)
    assert ends == 2  # 8-step episodes
    envs.close()


def test_tiny_ppo_run() -> None:
    from tianshou.data import Collector, VectorReplayBuffer
    from tianshou.trainer import OnPolicyTrainerParams

    torch.manual_seed(0)
    torch.set_num_threads(1)  # a tiny net: threads only contend with the env on 2 cores
    envs = make_envs(2)
    algo = make_ppo(envs)
    collector = Collector(algo, envs, VectorReplayBuffer(128, len(envs)))
    collector.reset()
    stats = collector.collect(n_step=32)
    assert stats.n_collected_steps == 32 and stats.n_collected_episodes == 4
    before = [p.detach().clone() for p in algo.policy.parameters()]
    result = algo.run_training(OnPolicyTrainerParams(
        training_collector=collector, max_epochs=1, epoch_num_steps=64,
        collection_step_num_env_steps=32, update_step_num_repetitions=1, batch_size=32,
        test_collector=None, test_in_training=False, show_progress=False))
    assert result.train_step >= 64 and result.update_step >= 1
    assert any(not torch.equal(a, b) for a, b in zip(before, algo.policy.parameters()))
    envs.close()
