"""Bad input to the commands that learn and evaluate, and to the env as other libraries call it,
tried deliberately (a red-team pass): each case is a clear washout-gym error naming what is
wrong and what is allowed, found before any work is done, or the documented behaviour, never a
traceback from deep inside Gymnasium or numba, and never results that silently count an
episode twice or checkpoints whose recorded env is not the one they were trained on.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from washout_gym.train.commands.cli import main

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
