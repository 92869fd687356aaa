"""Bad input to the commands that learn and evaluate, and to the env as other libraries call it,
tried deliberately (a red-team pass): each case is a clear washout-gym error naming what is
wrong and what is allowed, found before any work is done, or the documented behaviour, never a
traceback from deep inside Gymnasium or numba, and never results that silently count an
episode twice or checkpoints whose recorded env is not the one they were trained on.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from folder_holder import folder_held

from washout_gym.train.commands.cli import main

ENV_ID = "washout_gym.envs:SPMSWashout-v0"

# ---------------------------------------------------------------------------------------------
# Seeds on the command line
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seeds, needle", [
    (["-1"], "-1 is not allowed"),
    (["0", "0"], "a seed is repeated"),
    (["2147483648"], "2147483648 is not allowed"),
])
def test_evaluate_refuses_bad_seeds_before_flying(tmp_path: Path, capsys, seeds: list[str],
                                                  needle: str) -> None:
    # a negative seed was a gymnasium.error.Error traceback from the vector env's reset; a
    # repeated one flew the same episodes twice and counted them as two in the bootstrap
    out = tmp_path / "res"
    rc = main(["evaluate", "--agents", "reference", "--scenarios", "steps-surge-s0",
               "--seeds", *seeds, "--output", str(out), "--no-plots", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "--seeds" in err and needle in err and "distinct non-negative integers" in err
    assert "Traceback" not in err
    assert not (out / "results.csv").exists()


@pytest.mark.parametrize("option, value, needle", [
    ("--seeds", ["0", "0"], "experiment seeds (--seeds) [0, 0]: a seed is repeated"),
    ("--seeds", ["-1"], "experiment seeds (--seeds) [-1]: -1 is not allowed"),
    ("--eval-seeds", ["-1"], "evaluation seeds (--eval-seeds) [-1]: -1 is not allowed"),
    ("--eval-seeds", ["3", "3"], "evaluation seeds (--eval-seeds) [3, 3]: a seed is repeated"),
])
def test_experiment_refuses_bad_seeds_before_tuning(tmp_path: Path, capsys, option: str,
                                                    value: list[str], needle: str) -> None:
    # before: --seeds 0 0 tuned, trained the same run twice, then failed at the evaluation on
    # two agents of one name; --eval-seeds -1 tuned and trained, then a traceback
    rc = main(["experiment", "--tune-config", "tune/demo.yaml", "--tune-budget", "4",
               "--no-oracle", "--runs", str(tmp_path / "runs"), "--output",
               str(tmp_path / "res"), "--no-plots", "--no-progress", option, *value])
    out, err = capsys.readouterr()
    assert rc == 2, err
    assert needle in err and "Traceback" not in err
    assert "static tuning" not in out and not (tmp_path / "runs").exists()


# ---------------------------------------------------------------------------------------------
# Actions another library hands over read-only
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_read_only_actions_step_like_their_copies(dtype: type) -> None:
    # np.asarray of a JAX array, an np.broadcast_to view or a frozen buffer is read-only: it
    # was a numba TypeError ("No matching definition for argument type(s) readonly array")
    env = gym.make(ENV_ID, scenarios={"names": ["steps-surge-s0"]})
    action = np.linspace(-0.5, 0.5, 15).astype(dtype)
    frozen = action.copy()
    frozen.flags.writeable = False
    env.reset(seed=5)
    got = [env.step(frozen)[:2] for _ in range(3)]
    env.reset(seed=5)
    want = [env.step(action.copy())[:2] for _ in range(3)]
    for (o1, r1), (o2, r2) in zip(got, want):
        assert np.array_equal(o1, o2) and r1 == r2
    env.close()

    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                        scenarios={"names": ["steps-surge-s0"]})
    batch = np.broadcast_to(action, (3, 15))
    assert not batch.flags.writeable
    venv.reset(seed=5)
    got_v = venv.step(batch)[:2]
    venv.reset(seed=5)
    want_v = venv.step(np.array(batch))[:2]
    assert np.array_equal(got_v[0], want_v[0]) and np.array_equal(got_v[1], want_v[1])
    venv.close()


# ---------------------------------------------------------------------------------------------
# --resume: the run continued is the one the config and its env.json describe
# ---------------------------------------------------------------------------------------------

TINY_ENV = {"config": "env/spms.yaml",
            "overrides": {"scenarios": {"names": ["steps-surge-s0", "pulses-roll-s0"]},
                          "max_episode_steps": 16}}


def _tiny_run(tmp_path: Path, monkeypatch) -> Path:
    """A finished 32-step PPO run in ``tmp_path/runs/a``, trained from the working directory
    ``tmp_path`` with a relative ``output`` as a user's config has it."""
    monkeypatch.chdir(tmp_path)
    cfg = {"algo": "ppo", "seed": 0, "total_timesteps": 32, "n_envs": 2, "env": TINY_ENV,
           "policy": {"net_arch": [8]},
           "hyperparameters": {"n_steps": 16, "batch_size": 32, "n_epochs": 1},
           "evaluation": {"split": "validation", "every_steps": 1000, "max_scenarios": 1},
           "checkpoint_every_steps": 1000, "output": "runs/a"}
    (tmp_path / "ppo.yaml").write_text(yaml.safe_dump(cfg), encoding="utf-8")
    assert main(["train", "--config", "./ppo.yaml", "--no-progress"]) == 0
    return tmp_path / "runs" / "a"


def test_resume_in_another_env_is_refused_and_keeps_the_run(tmp_path: Path, monkeypatch,
                                                            capsys) -> None:
    # before: the run's env.json was rewritten to the new env (pkg:env/fsaa.yaml here), so
    # its best.zip, trained on the SPMS env, was loaded as an FSAA agent from then on
    run = _tiny_run(tmp_path, monkeypatch)
    before = {f: (run / f).read_bytes() for f in ("env.json", "last.zip", "best.zip",
                                                 "config.yaml", "state.json")}
    other = yaml.safe_load((tmp_path / "ppo.yaml").read_text(encoding="utf-8"))
    other["env"] = {**TINY_ENV, "config": "env/fsaa.yaml"}
    (tmp_path / "fsaa.yaml").write_text(yaml.safe_dump(other), encoding="utf-8")
    capsys.readouterr()
    rc = main(["train", "--config", "./fsaa.yaml", "--resume", "--total-timesteps", "64",
               "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "trained in another env" in err and "env.config" in err
    assert "env.files['reference']" in err and "--output runs/a --resume" in err
    assert {f: (run / f).read_bytes() for f in before} == before
    # its own config continues it
    assert main(["train", "--config", "runs/a/config.yaml", "--resume", "--total-timesteps",
                 "64", "--no-progress"]) == 0
    assert json.loads((run / "state.json").read_text())["num_timesteps"] >= 64


def test_resume_from_a_copied_runs_config_does_not_continue_the_original(
        tmp_path: Path, monkeypatch, capsys) -> None:
    # before: `--config runs/b/config.yaml --resume` in a copy of runs/a followed the copied
    # 'output: runs/a' and silently trained on (and rewrote) the original run
    run = _tiny_run(tmp_path, monkeypatch)
    copy = tmp_path / "runs" / "b"
    shutil.copytree(run, copy)
    before = {f.name: f.read_bytes() for f in run.iterdir() if f.is_file()}
    capsys.readouterr()
    rc = main(["train", "--config", "runs/b/config.yaml", "--resume", "--total-timesteps",
               "64", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "is the config of the run in" in err and "--output" in err and "runs/b" in err
    assert {f.name: f.read_bytes() for f in run.iterdir() if f.is_file()} == before
    # named explicitly, the copy continues (and the original stays as it was)
    assert main(["train", "--config", "runs/b/config.yaml", "--output", "runs/b", "--resume",
                 "--total-timesteps", "64", "--no-progress"]) == 0
    assert json.loads((copy / "state.json").read_text())["num_timesteps"] >= 64
    assert {f.name: f.read_bytes() for f in run.iterdir() if f.is_file()} == before
    assert yaml.safe_load((copy / "config.yaml").read_text())["output"] == "runs/b"


# ---------------------------------------------------------------------------------------------
# Two commands writing one output folder
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("command, written", [
    (["tune", "--config", "tune/demo.yaml", "--budget", "4", "--no-progress"],
     ["config.yaml", "best.json", "history.csv"]),
    (["tune", "--policy", "tune/policy_demo.yaml", "--generations", "1", "--no-progress"],
     ["policy.json", "checkpoint.json"]),
    (["fit-forecast", "--no-progress"], ["forecaster.json", "mpc.yaml", "fit.csv"]),
])
def test_a_second_writer_into_a_busy_output_folder_is_refused(
        tmp_path: Path, capsys, command: list[str], written: list[str]) -> None:
    # before: two tunings into one --output both ran; the folder kept the second one's
    # config.yaml (seed 2) beside the first one's best.json (seed 1)
    out = tmp_path / "out"
    with folder_held(out):
        status = main([*command, "--output", str(out)])
        err = capsys.readouterr().err
        assert status == 2, err
        assert "output folder" in err and "in use by another washout-gym process" in err
        assert not any((out / f).exists() for f in written)


# ---------------------------------------------------------------------------------------------
# A config path that names a folder
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("spelling", ["./configs.yaml", "configs.yaml", "{abs}"])
def test_a_config_that_is_a_folder_is_named_so(tmp_path: Path, monkeypatch, capsys,
                                               spelling: str) -> None:
    # before: "config file './configs.yaml' not found", though it is there (a folder)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "configs.yaml").mkdir()
    path = spelling.format(abs=tmp_path / "configs.yaml")
    assert main(["train", "--config", path]) == 2
    err = capsys.readouterr().err
    # a long absolute path is shortened in the middle when printed (errors.WashoutGymError)
    assert "configs.yaml' is a folder, not a file" in err and "not found" not in err
    if len(path) < 40:
        assert f"config file '{path}' is a folder, not a file" in err


def test_resume_and_overwrite_together_are_refused(tmp_path: Path, capsys) -> None:
    # before: both were accepted and --overwrite silently ignored (the run was continued)
    with pytest.raises(SystemExit) as exc:
        main(["train", "--config", "train/ppo_demo.yaml", "--output", str(tmp_path / "run"),
              "--resume", "--overwrite"])
    assert exc.value.code == 2
    assert "--overwrite: not allowed with argument --resume" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_train_never_writes_into_another_commands_output(tmp_path: Path, capsys) -> None:
    # before: `train --output DIR` into a tuning's folder replaced the tuning's config.yaml
    tuned = tmp_path / "tuned"
    tuned.mkdir()
    (tuned / "config.yaml").write_text("# resolved tune config\nbudget: 4\n")
    (tuned / "best.json").write_text("{}\n")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "config.yaml").write_text("# my notes\n")
    for folder, said in ((tuned, "holds a static tuning"),
                         (mine, "config.yaml not written by washout-gym")):
        before = {f.name: f.read_bytes() for f in folder.iterdir()}
        for extra in ([], ["--overwrite"]):
            assert main(["train", "--config", "train/ppo_demo.yaml", "--output", str(folder),
                         "--no-progress", *extra]) == 2
            err = capsys.readouterr().err
            assert said in err and "nothing was changed" in err, err
            assert {f.name: f.read_bytes() for f in folder.iterdir()
                    if f.name != ".lock"} == before
