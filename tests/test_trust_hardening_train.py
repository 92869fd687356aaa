"""Issue 17, class 6: a failed command must not destroy earlier work. A ``train`` re-run into a
finished run folder with a config that fails (an unknown scenario, a held-out pool), or without
``--overwrite``, leaves every file of the earlier run as it was."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from washout_gym.envs.util.errors import CheckpointError, ConfigError, ScenarioError
from washout_gym.train.learning.training import read_train_config, train

KEPT = ("best.zip", "last.zip", "state.json", "eval.csv", "config.yaml", "env.json")


def _cfg(run: Path, names: list[str]) -> dict:
    return {"algo": "ppo", "total_timesteps": 32, "n_envs": 2, "output": str(run),
            "env": {"config": "env/spms.yaml",
                    "overrides": {"scenarios": {"names": names}, "max_episode_steps": 4}},
            "hyperparameters": {"n_steps": 16, "batch_size": 32}}


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = tmp_path_factory.mktemp("train") / "run"
    train(read_train_config(_cfg(run, ["steps-surge-s0"])), progress=False)
    assert all((run / n).is_file() for n in KEPT)
    return run


def _snapshot(run: Path) -> dict[str, bytes]:
    return {n: (run / n).read_bytes() for n in KEPT}


def test_failed_train_rerun_with_unknown_scenario_keeps_the_run(finished: Path) -> None:
    before = _snapshot(finished)
    with pytest.raises((ScenarioError, ConfigError), match="no-such-scenario"):
        train(read_train_config(_cfg(finished, ["no-such-scenario"])), progress=False,
              overwrite=True)  # even with --overwrite: validated before anything is removed
    assert _snapshot(finished) == before


def test_failed_train_rerun_without_overwrite_keeps_the_run(finished: Path) -> None:
    before = _snapshot(finished)
    with pytest.raises(CheckpointError, match=r"already holds a run \(best.zip, last.zip, "
                                              r"state.json, eval.csv\).*--overwrite"):
        train(read_train_config(_cfg(finished, ["pulses-roll-s0"])), progress=False)
    assert _snapshot(finished) == before


def test_failed_train_rerun_through_the_cli_exits_2_and_keeps_the_run(finished: Path,
                                                                      capsys) -> None:
    from washout_gym.train.commands.cli import main

    before = _snapshot(finished)
    status = main(["train", "--config", str(finished / "config.yaml"), "--no-progress"])
    assert status == 2
    assert "already holds a run" in capsys.readouterr().err
    assert _snapshot(finished) == before


def test_train_overwrite_replaces_the_run(finished: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    first = (run / "config.yaml").read_text(encoding="utf-8")
    res = train(read_train_config(_cfg(run, ["pulses-roll-s0"])), progress=False,
                overwrite=True)
    assert res.num_timesteps >= 32
    assert "pulses-roll-s0" in (run / "config.yaml").read_text(encoding="utf-8") != first
    assert (run / "best.zip").is_file() and (run / "last.zip").is_file()
