"""The CleanRL-style single-file PPO (train/learning/cleanrl_ppo.py): Gymnasium's vector API only
(SyncVectorEnv, SAME_STEP autoreset, the usual wrapper chain) on a registered id, a couple of
thousand steps; the outputs are complete files."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from washout_gym.train.learning import cleanrl_ppo

ARGS = ["--scenarios", "steps-surge-s0", "sines-roll-s0", "--max-episode-steps", "64",
        "--num-envs", "4", "--num-steps", "64", "--total-timesteps", "2048",
        "--update-epochs", "2", "--quiet"]


def test_same_step_vector_env_with_wrapper_chain() -> None:
    args = cleanrl_ppo.parse_args(ARGS[:3] + ["--max-episode-steps", "3"])
    envs = gym.vector.SyncVectorEnv([cleanrl_ppo.make_env(args, i) for i in range(2)],
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    obs, _ = envs.reset(seed=0)
    for _ in range(3):
        obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
    assert trunc.all() and not term.any()
    # SAME_STEP: the returned obs is the next episode's first, the last one in final_obs
    assert info["_final_obs"].all()
    assert np.stack(info["final_obs"]).shape == (2, 87)
    assert (info["final_info"]["episode"]["l"] == 3).all()
    assert np.isfinite(obs).all() and np.abs(obs).max() <= 10.0
    envs.close()


def test_trains_a_few_thousand_steps(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = cleanrl_ppo.parse_args([*ARGS, "--output", str(out)])
    torch.manual_seed(args.seed)
    before = cleanrl_ppo.Agent(87, 15, args.hidden, args.log_std_init).state_dict()
    summary = cleanrl_ppo.train(args)
    assert summary["global_step"] == 2048
    rows = summary["rows"]
    assert len(rows) == 8 and sum(r["episodes"] for r in rows) == 2048 // 64
    assert all(math.isfinite(r["mean_return"]) and r["mean_return"] <= 0 for r in rows)
    assert all(math.isfinite(r["value_loss"]) for r in rows)
    after = summary["agent"].state_dict()
    assert any(not torch.equal(before[k], after[k]) for k in before)
    # complete outputs, written atomically (no temporary files left)
    assert json.loads((out / "config.json").read_text())["total_timesteps"] == 2048
    with open(out / "progress.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 8
    state = torch.load(out / "agent.pt")
    assert set(state) == set(after)
    assert sorted(p.name for p in out.iterdir()) == ["agent.pt", "config.json",
                                                     "progress.csv"]


def test_cli_entry(capsys) -> None:  # noqa: ANN001 - pytest fixture
    assert cleanrl_ppo.main(["--scenarios", "sines-roll-s0", "--max-episode-steps", "8",
                             "--num-envs", "2", "--num-steps", "8", "--total-timesteps",
                             "16", "--quiet"]) == 0
    assert "done: 16 steps" in capsys.readouterr().out
