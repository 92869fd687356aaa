"""RLlib (Ray): PPO on the registered id, sampling from the native vector env
(``gym_env_vectorize_mode="vector_entry_point"``: one batched core per env runner), on a local
Ray instance and on a two-node Ray cluster (``ray.cluster_utils.Cluster``: two Ray nodes, each
its own raylet and object store, as processes on this machine), where each node runs one env
runner and both are checked to have stepped their env.

RLlib pins an older Gymnasium (ray 2.60: gymnasium 1.2.2), so this runs in its own venv:
``make test-rllib`` (marked ``rllib``, outside the default run)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytestmark = pytest.mark.rllib

pytest.importorskip("ray.rllib", reason="RLlib is not installed: make test-rllib (own venv, "
                    "pip install -e '.[rllib]')")

import ray  # noqa: E402
from ray.rllib.algorithms.ppo import PPOConfig  # noqa: E402

ENV_ID = "washout_gym.envs:SPMSWashout-v0"
TINY = {"scenarios": {"names": ["steps-surge-s0", "pulses-roll-s0"]}, "max_episode_steps": 16}


@pytest.fixture
def local_ray():  # noqa: ANN201 - a generator fixture
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.fixture
def two_node_cluster():  # noqa: ANN201 - a generator fixture
    """A head node and a worker node, one CPU each, and the driver connected to the head by
    its address (as ``ray.init(address=...)`` connects to a real cluster)."""
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, connect=False,
                      head_node_args={"num_cpus": 1, "include_dashboard": False})
    cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    ray.init(address=cluster.address, log_to_driver=False)
    try:
        yield cluster
    finally:
        ray.shutdown()
        cluster.shutdown()


def ppo_config(num_envs: int = 4, num_env_runners: int = 0) -> PPOConfig:
    return (
        PPOConfig()
        .environment(ENV_ID, env_config=TINY)
        .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=num_envs,
                     num_cpus_per_env_runner=1, gym_env_vectorize_mode="vector_entry_point")
        .training(train_batch_size_per_learner=128, minibatch_size=64, num_epochs=1,
                  lr=3e-4)
        .rl_module(model_config={"fcnet_hiddens": [32, 32]})
        .debugging(seed=0)
    )


def test_ppo_two_iterations_on_native_vector_env(local_ray: None) -> None:
    import gymnasium as gym
    import torch

    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    algo = ppo_config(4).build_algo()
    try:
        env = algo.env_runner.env.unwrapped
        assert isinstance(env, WashoutTuningVectorEnv) and env.num_envs == 4
        print(f"gymnasium {gym.__version__}, ray {ray.__version__}")
        steps = 0
        for it in range(2):
            res = algo.train()
            er = res["env_runners"]
            steps = int(er["num_env_steps_sampled_lifetime"])
            ret = float(er["episode_return_mean"])
            print(f"iteration {it + 1}: env steps {steps}, episodes "
                  f"{int(er['num_episodes_lifetime'])}, mean episode length "
                  f"{float(er['episode_len_mean']):g}, mean return {ret:.4f}")
            assert math.isfinite(ret) and ret <= 0.0
            # 16-step episodes truncated inside the env (no TimeLimit from RLlib)
            assert float(er["episode_len_mean"]) == 16.0
        assert steps >= 256
        obs, _ = env.reset(seed=0)
        act = algo.get_module().forward_inference({"obs": torch.from_numpy(obs)})
        assert np.isfinite(act["action_dist_inputs"].detach().numpy()).all()
    finally:
        algo.stop()


def test_ppo_on_a_two_node_cluster_runs_env_runners_on_both_nodes(two_node_cluster) -> None:
    """Two remote env runners, one CPU each, on two one-CPU nodes: Ray must place one on each
    node. Each runner's env is instrumented from inside its own process (node id, pid, a count
    of the agent steps it took); after two PPO iterations both nodes' envs have stepped."""
    from washout_gym.envs.vector_env import WashoutTuningVectorEnv

    nodes = {n["NodeID"] for n in ray.nodes() if n["Alive"]}
    assert len(nodes) == 2

    # local functions: cloudpickle ships them by value to the env-runner processes
    def instrument(runner):  # noqa: ANN001, ANN202
        import os

        import ray as ray_in_worker

        env = runner.env.unwrapped
        env.steps_taken = 0
        inner = env.step

        def counted_step(actions):  # noqa: ANN001, ANN202
            env.steps_taken += env.num_envs
            return inner(actions)

        env.step = counted_step
        return {"node": ray_in_worker.get_runtime_context().get_node_id(), "pid": os.getpid(),
                "env": type(env).__name__, "members": env.num_envs}

    def steps(runner):  # noqa: ANN001, ANN202
        import ray as ray_in_worker

        env = runner.env.unwrapped
        return ray_in_worker.get_runtime_context().get_node_id(), env.steps_taken

    algo = ppo_config(num_envs=4, num_env_runners=2).build_algo()
    try:
        group = algo.env_runner_group
        where = group.foreach_env_runner(instrument, local_env_runner=False)
        print(f"env runners: {where}")
        assert {w["node"] for w in where} == nodes          # one on each node
        assert len({w["pid"] for w in where}) == 2
        assert all(w["env"] == WashoutTuningVectorEnv.__name__ and w["members"] == 4
                   for w in where)
        for it in range(2):
            er = algo.train()["env_runners"]
            print(f"iteration {it + 1}: env steps {int(er['num_env_steps_sampled_lifetime'])}, "
                  f"mean return {float(er['episode_return_mean']):.4f}")
            assert math.isfinite(float(er["episode_return_mean"]))
        taken = dict(group.foreach_env_runner(steps, local_env_runner=False))
        print(f"agent steps taken per node: {taken}")
        assert set(taken) == nodes and all(n >= 64 for n in taken.values())
        assert int(er["num_env_steps_sampled_lifetime"]) >= 256
    finally:
        algo.stop()
