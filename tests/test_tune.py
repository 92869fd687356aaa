"""Static tuning: a tiny CMA-ES run writes its outputs; malformed configs are clear errors."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from washout_gym.agents import StaticAgent
from washout_gym.envs.errors import ConfigError
from washout_gym.train.tuning import read_tune_config, run_tuning

ENV = {"config": "env/spms_static.yaml",
       "overrides": {"scenarios": {"names": ["steps-surge-s0"]}, "max_episode_steps": 20}}


def test_tiny_tuning_run(tmp_path: Path) -> None:
    cfg = read_tune_config({"env": ENV, "seed": 1, "budget": 7, "population": 3,
                            "output": str(tmp_path / "tuned")})
    res = run_tuning(cfg, progress=False)
    out = tmp_path / "tuned"
    for f in ("best.json", "history.csv", "convergence.png", "config.yaml"):
        assert (out / f).is_file(), f
    agent = StaticAgent.load(out / "best.json")
    assert agent.train_score == pytest.approx(res.best_score)
    assert res.best_score >= res.reference_score  # the reference (a = 0) is a candidate
    rows = list(csv.DictReader((out / "history.csv").open()))
    assert int(rows[-1]["evaluations"]) >= 7
    # the resolved config reproduces the run
    again = read_tune_config(out / "config.yaml")
    assert again.budget == 7 and again.env.overrides == ENV["overrides"]


def test_tune_config_errors(tmp_path: Path) -> None:
    base = {"env": ENV, "budget": 4, "output": str(tmp_path)}
    with pytest.raises(ConfigError, match="unknown key"):
        read_tune_config({**base, "popsize": 4})
    with pytest.raises(ConfigError, match="held-out"):
        read_tune_config({**base, "env": {"config": "env/spms_static.yaml",
                                          "overrides": {"scenarios": {"split": "heldout"}}}})
    with pytest.raises(ConfigError, match="held-out"):
        read_tune_config({**base, "env": {"config": "env/spms_static.yaml", "overrides": {
            "scenarios": {"names": ["multisine-lateral-s0"]}}}})
    with pytest.raises(ConfigError, match="static env"):
        read_tune_config({**base, "env": {"config": "env/spms.yaml"}})
    with pytest.raises(ConfigError, match="budget"):
        read_tune_config({**base, "budget": "many"})


def test_washout_yaml_is_the_tuned_vector(tmp_path: Path) -> None:
    """washout.yaml makes the tuned vector the env's reference: a = 0 then gives the tuned
    parameters (residual learning around the tuned set)."""
    import numpy as np

    from washout_gym.envs.config.env import load_env_config
    from washout_gym.train.cli import main

    cfg = read_tune_config({"env": ENV, "budget": 3, "population": 2,
                            "output": str(tmp_path / "t")})
    run_tuning(cfg, progress=False)
    (tmp_path / "t" / "washout.yaml").unlink()
    assert main(["tune", "--export-washout", str(tmp_path / "t" / "best.json")]) == 0
    agent = StaticAgent.load(tmp_path / "t" / "best.json")
    env = cfg.env.build()
    tuned = env.action_to_params(agent.action[None])[0]
    res = load_env_config("env/spms.yaml", reference=str(tmp_path / "t" / "washout.yaml"))
    assert np.allclose(res.action_to_params(np.zeros((1, len(res.action))))[0], tuned)
