"""Agents: the predict() interface and save/load round trips of every agent type."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from washout_gym.agents import ReferenceAgent, StaticAgent, load_agent, parse_agent_spec
from washout_gym.envs.config.env import load_env_config
from washout_gym.envs.util.errors import CheckpointError

NAMES = ["steps-surge-s0"]


@pytest.fixture(scope="module")
def cfg():
    return load_env_config("env/spms.yaml", scenarios={"names": NAMES}, max_episode_steps=5)


def test_reference_returns_zeros_and_round_trips(cfg, tmp_path: Path) -> None:
    a = ReferenceAgent()
    a.bind(cfg)
    obs = np.zeros((3, 58), dtype=np.float32)
    act, state = a.predict(obs)
    assert act.shape == (3, len(cfg.action)) and not act.any() and state is None
    single, _ = a.predict(obs[0])
    assert single.shape == (len(cfg.action),)
    p = a.save(tmp_path / "ref.json")
    b = ReferenceAgent.load(p)
    b.bind(cfg)
    assert np.array_equal(b.predict(obs)[0], act)


def test_static_round_trip(cfg, tmp_path: Path) -> None:
    names = tuple(p.name for p in cfg.action)
    vec = np.linspace(-0.5, 0.5, len(names))
    a = StaticAgent(vec, names, name="tuned", train_score=-1.5, extra={"tuner": {"seed": 3}})
    p = a.save(tmp_path / "best.json")
    b = load_agent(f"tuned:{p}")
    b.bind(cfg)
    assert isinstance(b, StaticAgent) and b.train_score == -1.5
    act, _ = b.predict(np.zeros((2, 10), dtype=np.float32))
    assert np.allclose(act, vec[None].astype(np.float32))
    assert json.loads(p.read_text())["tuner"] == {"seed": 3}


def test_static_action_set_mismatch(cfg) -> None:
    a = StaticAgent([0.0, 0.0], ("gain_x", "gain_y"))
    with pytest.raises(CheckpointError, match="action set"):
        a.bind(cfg)


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_sb3_round_trip(algo: str, cfg, tmp_path: Path) -> None:
    import torch

    from washout_gym.agents.algorithms import algorithm_class
    from washout_gym.agents.sb3 import SB3Agent
    from washout_gym.envs.sb3_vec_env import WashoutSB3VecEnv

    torch.set_num_threads(1)
    venv = WashoutSB3VecEnv(2, cfg)
    kw = {"n_steps": 8, "batch_size": 16} if algo == "ppo" else {"learning_starts": 0,
                                                                  "buffer_size": 100}
    model = algorithm_class(algo)("MlpPolicy", venv, seed=0, device="cpu", **kw)
    agent = SB3Agent(model, algo, action_names=tuple(p.name for p in cfg.action),
                     env_spec={"config": "env/spms.yaml", "overrides": {}})
    path = agent.save(tmp_path / "best.zip")
    obs = venv.reset()
    loaded = load_agent(f"{algo}:{tmp_path}")  # a run folder resolves to best.zip
    loaded.bind(cfg)
    assert loaded.kind == algo
    assert np.allclose(loaded.predict(obs)[0], agent.predict(obs)[0], atol=1e-6)
    assert path.is_file() and (tmp_path / "env.json").is_file()


def test_missing_and_corrupt_checkpoints(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="does not exist"):
        load_agent(f"ppo:{tmp_path / 'nope.zip'}")
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip")
    with pytest.raises(CheckpointError, match=str(bad)):
        load_agent(f"ppo:{bad}")
    bad_json = tmp_path / "bad.json"
    bad_json.write_text("{")
    with pytest.raises(CheckpointError, match="unreadable"):
        load_agent(f"tuned:{bad_json}")
    with pytest.raises(CheckpointError, match="holds no checkpoint"):
        load_agent(f"sac:{tmp_path}")


def test_agent_spec_parsing() -> None:
    assert parse_agent_spec("reference") == ("reference", "reference", None)
    assert parse_agent_spec("ppo_s1=ppo:runs/x") == ("ppo_s1", "ppo", "runs/x")
    with pytest.raises(CheckpointError, match="unknown kind"):
        parse_agent_spec("dqn:x")
    with pytest.raises(CheckpointError, match="needs a path"):
        parse_agent_spec("ppo")
