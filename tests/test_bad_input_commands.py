"""Bad input to the commands that learn and evaluate, and to the env as other libraries call it,
tried deliberately (a red-team pass): each case is a clear washout-gym error naming what is
wrong and what is allowed, found before any work is done, or the documented behaviour, never a
traceback from deep inside Gymnasium or numba, and never results that silently count an
episode twice or checkpoints whose recorded env is not the one they were trained on.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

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
