"""Training: a tiny run gives a loadable model; resume continues the step count after an
interruption; malformed configs and missing checkpoints are clear errors."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from washout_gym.agents import load_agent
from washout_gym.envs.util.errors import CheckpointError, ConfigError
from washout_gym.train.commands.cli import main
from washout_gym.train.learning.training import read_train_config, train

ENV = {"config": "env/spms.yaml",
       "overrides": {"scenarios": {"names": ["steps-surge-s0", "pulses-roll-s0"]},
                     "max_episode_steps": 16}}


def tiny(out: Path, **kw: Any) -> dict[str, Any]:
    d = {"algo": "ppo", "seed": 0, "total_timesteps": 128, "n_envs": 2, "env": ENV,
         "policy": {"net_arch": [16, 16], "activation": "tanh"},
         "hyperparameters": {"n_steps": 16, "batch_size": 32, "n_epochs": 1},
         "normalize_reward": True,
         "evaluation": {"split": "validation", "every_steps": 64, "max_scenarios": 1},
         "checkpoint_every_steps": 64, "output": str(out)}
    d.update(kw)
    return d


def test_tiny_training_run_gives_loadable_model(tmp_path: Path) -> None:
    res = train(read_train_config(tiny(tmp_path / "run")), progress=False)
    run = tmp_path / "run"
    assert res.num_timesteps >= 128 and not res.interrupted
    for f in ("last.zip", "best.zip", "config.yaml", "env.json", "state.json", "eval.csv"):
        assert (run / f).is_file(), f
    import zipfile

    # the normalisation statistics travel inside each checkpoint, as arrays (no pickle)
    with zipfile.ZipFile(run / "best.zip") as zf:
        assert "washout_gym/vecnormalize/ret_var.npy" in zf.namelist()
    assert not list(run.glob("*.pkl"))
    assert any((run / "tb").rglob("events.*"))
    agent = load_agent(f"ppo:{run}")
    assert agent.action_names is not None and len(agent.action_names) == 15
    # the resolved config reads back to the same run
    assert read_train_config(run / "config.yaml").to_dict() == \
        read_train_config(tiny(run)).to_dict()


def test_the_run_records_its_config_as_the_user_named_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # before: relative to the run folder, so a run written elsewhere named the working
    # directory's folders ("# resolved training config (from ../../work/train.yaml)")
    import yaml

    work = tmp_path / "work"
    work.mkdir()
    (work / "train.yaml").write_text(yaml.safe_dump(tiny(tmp_path / "runs" / "run",
                                                         total_timesteps=32)))
    monkeypatch.chdir(work)
    train(read_train_config("train.yaml"), progress=False)
    first = (tmp_path / "runs" / "run" / "config.yaml").read_text().splitlines()[0]
    assert first.startswith("# resolved training config (from train.yaml); reproduce with")


def test_resume_after_interruption_continues_step_count(tmp_path: Path, monkeypatch) -> None:
    from washout_gym.envs.sb3_vec_env import WashoutSB3VecEnv

    orig = WashoutSB3VecEnv.step_wait
    calls = {"n": 0}

    def interrupted_step(self: WashoutSB3VecEnv) -> Any:   # a Ctrl-C at the 40th step
        calls["n"] += 1
        if calls["n"] == 40:
            raise KeyboardInterrupt
        return orig(self)

    cfg = read_train_config(tiny(tmp_path / "run", total_timesteps=160))
    monkeypatch.setattr(WashoutSB3VecEnv, "step_wait", interrupted_step)
    res = train(cfg, progress=False)
    assert res.interrupted and (tmp_path / "run" / "last.zip").is_file()
    first = json.loads((tmp_path / "run" / "state.json").read_text())["num_timesteps"]
    assert 0 < first < 160
    monkeypatch.setattr(WashoutSB3VecEnv, "step_wait", orig)
    res2 = train(cfg, resume=True, progress=False)
    assert not res2.interrupted
    assert res2.num_timesteps >= 160
    from stable_baselines3 import PPO

    assert PPO.load(tmp_path / "run" / "last.zip").num_timesteps == res2.num_timesteps


def test_malformed_configs(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="allowed: .*learning_rate"):
        read_train_config(tiny(tmp_path, hyperparameters={"learnin_rate": 1e-3}))
    with pytest.raises(ConfigError, match="activation"):
        read_train_config(tiny(tmp_path, policy={"activation": "torch.nn.ReLU"}))
    with pytest.raises(ConfigError, match="net_arch"):
        read_train_config(tiny(tmp_path, policy={"net_arch": "dict(pi=[64])"}))
    with pytest.raises(ConfigError, match="algo"):
        read_train_config(tiny(tmp_path, algo="a2c"))
    with pytest.raises(ConfigError, match="held-out"):
        read_train_config(tiny(tmp_path, env={"config": "env/spms.yaml", "overrides": {
            "scenarios": {"split": "heldout"}}}))
    with pytest.raises(ConfigError, match="evaluation.split"):
        read_train_config(tiny(tmp_path, evaluation={"split": "heldout"}))


def test_resume_without_checkpoint_and_cli_errors(tmp_path: Path, capsys) -> None:
    with pytest.raises(CheckpointError, match="last.zip"):
        train(read_train_config(tiny(tmp_path / "none")), resume=True, progress=False)
    bad = tmp_path / "bad.yaml"
    bad.write_text("algo: ppo\ntotal_timesteps: 10\noutput: x\nenv: {}\nbogus: 1\n")
    assert main(["train", "--config", str(bad)]) == 2
    assert "bogus" in capsys.readouterr().err
    assert main(["evaluate", "--agents", f"ppo:{tmp_path / 'missing.zip'}",
                 "--scenarios", "steps-surge-s0", "--output", str(tmp_path / "e")]) == 2
    assert "missing.zip" in capsys.readouterr().err


def test_context_run_with_a_bank_is_copied_and_evaluated_on_its_own(tmp_path: Path) -> None:
    """A run choosing among a bank of vectors, with the shadow reward and the validation
    headline as its score: the experiment's copy of it (train/experiment/copies.py) carries the
    bank, is loadable after the run folder is gone, and acts with one weight per bank vector."""
    import shutil

    import numpy as np

    from washout_gym.train.common.run_config import EnvSpec
    from washout_gym.train.evaluation.evaluation import agent_env_config, run_episodes
    from washout_gym.train.experiment.copies import copy_sb3_run

    names = [p.name for p in read_train_config(tiny(tmp_path / "x")).env.build().action]
    bank = tmp_path / "bank.json"
    bank.write_text(json.dumps({"kind": "bank", "action_names": names,
                                "vectors": [{"label": "a", "action": [0.0] * 15},
                                            {"label": "b", "action": [0.3] * 15}]}))
    env = {"config": "env/spms.yaml", "overrides": {
        **ENV["overrides"], "action_bank": {"file": str(bank)}, "decision_interval": 0.2,
        "reward": {"mode": "shadow_log_ratio"}, "scenarios": {
            "names": ["steps-surge-s0", "pulses-roll-s0"], "sampling": "family"}}}
    cfg = read_train_config(tiny(tmp_path / "run", env=env, evaluation={
        "split": "validation", "every_steps": 64, "max_scenarios": 2, "score": "headline"}))
    train(cfg, progress=False)
    state = json.loads((tmp_path / "run" / "state.json").read_text())
    assert all(np.isfinite(e["score"]) for e in state["evaluations"])
    dest = copy_sb3_run(tmp_path / "run", tmp_path / "copy" / "ppo")
    shutil.rmtree(tmp_path / "run")
    bank.unlink()                                  # the copy holds its own bank file
    agent = load_agent(f"ppo:{dest}")
    ev = EnvSpec("env/spms.yaml", {"max_episode_steps": 16})
    ecfg = agent_env_config(agent, ev, ["steps-surge-s1"])
    assert ecfg.bank is not None and ecfg.action_size == 2
    assert ecfg.decision_interval == 0.2                   # the agent's own decision interval
    rows = run_episodes(agent, ecfg, ["steps-surge-s1"])
    assert np.isfinite(rows[0]["perceived_error_rms"])


def test_validation_at_start_scores_the_untrained_policy_first(tmp_path: Path) -> None:
    import csv

    cfg = tiny(tmp_path / "run", evaluation={"split": "validation", "every_steps": 64,
                                            "max_scenarios": 1, "at_start": True})
    res = train(read_train_config(cfg), progress=False)
    rows = list(csv.DictReader((tmp_path / "run" / "eval.csv").open()))
    assert [int(r["step"]) for r in rows][0] == 0 and len(rows) >= 2
    assert res.best_score == max(float(r["score"]) for r in rows)
    assert read_train_config(tmp_path / "run" / "config.yaml").evaluation.at_start is True
    with pytest.raises(ConfigError, match="at_start"):
        read_train_config(tiny(tmp_path / "bad", evaluation={"at_start": "yes"}))


@pytest.mark.parametrize("algo, total, match", [
    ("ppo", 16, r"expected at least 32, one PPO rollout \(hyperparameters.n_steps 16 x "
                r"n_envs 2\).*updates its policy only on whole rollouts"),
    ("recurrent_ppo", 31, r"expected at least 32, one RecurrentPPO rollout"),
    ("sac", 16, r"expected more than hyperparameters.learning_starts \(16\).*never train"),
    ("td3", 8, r"expected more than hyperparameters.learning_starts \(16\)"),
])
def test_a_total_that_would_not_train_as_asked_is_refused(tmp_path: Path, algo: str,
                                                          total: int, match: str) -> None:
    """Before: a total below one PPO rollout trained the whole rollout (train --total-timesteps
    64 on train/ppo.yaml: 4,096 steps, "(6400 %)"), and SAC / TD3 with a total of at most
    learning_starts made no update at all."""
    hyper = {"n_steps": 16, "batch_size": 32, "n_epochs": 1} if "ppo" in algo else \
        {"learning_starts": 16, "batch_size": 8, "buffer_size": 200}
    with pytest.raises(ConfigError, match=match):
        read_train_config(tiny(tmp_path / "run", algo=algo, total_timesteps=total,
                               hyperparameters=hyper))
    read_train_config(tiny(tmp_path / "run", algo=algo, total_timesteps=32,
                           hyperparameters=hyper))


def test_a_total_below_one_rollout_is_refused_by_the_command(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert main(["train", "--total-timesteps", "64", "--output", str(out)]) == 2
    err = capsys.readouterr().err
    assert "pkg:train/ppo.yaml: key 'total_timesteps' (--total-timesteps): value 64" in err
    assert "at least 4096, one PPO rollout (hyperparameters.n_steps 64 x n_envs 64)" in err
    assert not out.exists()


def test_a_total_between_rollouts_is_rounded_up_and_said(tmp_path: Path, monkeypatch,
                                                         capsys) -> None:
    """40 steps with 32-step rollouts train 64: said before training, and the progress
    counts to 64, never past 100 % (before: 64/40 steps, 160 %)."""
    monkeypatch.setenv("WASHOUT_GYM_PROGRESS", "lines")
    res = train(read_train_config(tiny(tmp_path / "run", total_timesteps=40)))
    assert res.num_timesteps == 64
    cap = capsys.readouterr()
    assert ("train ppo: total_timesteps 40 rounded up to 64 steps: SB3 trains whole rounds "
            "of 32 env steps, one PPO rollout (hyperparameters.n_steps 16 x n_envs 2)") \
        in cap.out
    shares = [int(p) for p in re.findall(r"\((\d+) %\)", cap.err)]
    assert shares and max(shares) <= 100 and "64/64 steps (100 %)" in cap.err
    # resumed to 80: from step 64 one more rollout, to 96
    res = train(read_train_config(tiny(tmp_path / "run", total_timesteps=80)), resume=True)
    cap = capsys.readouterr()
    assert res.num_timesteps == 96 and "rounded up to 96 steps from step 64" in cap.out
    assert max(int(p) for p in re.findall(r"\((\d+) %\)", cap.err)) <= 100
