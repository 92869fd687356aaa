"""Interruptions: ``washout-gym train`` killed with SIGINT and with SIGKILL at random (seeded)
points. The last checkpoint loads, ``--resume`` continues the step count, and no results file
(config, state, eval CSV, checkpoints with their VecNormalize statistics) is ever half-written.

SIGINT used to fail now and then (3 of 60 runs of this test in a loop) when it landed while the
compiled physics (numba) was being called: the KeyboardInterrupt raised inside the dispatcher
came out as a ``SystemError`` that ended the run without a checkpoint. Training now turns the
signal into a flag that stops the run between two env steps (train/learning/training.py), so the
test runs without any retry.

Plus a stress test of the atomic writers themselves: a writer process SIGKILLed at random
moments while rewriting large CSV/JSON/YAML files never leaves a partial file behind.
"""

from __future__ import annotations

import csv
import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path
from typing import Any

import pytest
import yaml

ENV = {"config": "env/spms.yaml",
       "overrides": {"scenarios": {"names": ["steps-surge-s0", "pulses-roll-s0"]},
                     "max_episode_steps": 16}}


def tiny_config(tmp: Path, total: int) -> Path:
    cfg = {"algo": "ppo", "seed": 0, "total_timesteps": total, "n_envs": 2, "env": ENV,
           "policy": {"net_arch": [16, 16], "activation": "tanh"},
           "hyperparameters": {"n_steps": 16, "batch_size": 32, "n_epochs": 1},
           "normalize_reward": True,
           # validation and checkpoints every rollout: results files are rewritten often,
           # so a kill is likely to land while one is being written
           "evaluation": {"split": "validation", "every_steps": 64, "max_scenarios": 1},
           "checkpoint_every_steps": 32, "output": str(tmp / "run")}
    path = tmp / "tiny.yaml"
    path.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    return path


def _default_sigint() -> None:
    # A process started in the background by a shell without job control (nohup ... &, some
    # CI runners) inherits SIGINT *ignored*, and Python then installs no KeyboardInterrupt
    # handler: give the child the default disposition, as a terminal's Ctrl-C would find it.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def launch(*args: str) -> subprocess.Popen[str]:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-m", "washout_gym.train.commands.cli", "train", *args,
                             "--no-progress"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env,
                            preexec_fn=_default_sigint)


def wait_for(path: Path, proc: subprocess.Popen[str], timeout: float = 240.0) -> None:
    t0 = time.monotonic()
    while not path.is_file():
        if proc.poll() is not None:
            out = proc.stdout.read() if proc.stdout else ""
            pytest.fail(f"training ended (rc {proc.returncode}) before {path.name}:\n{out}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            pytest.fail(f"no {path.name} after {timeout} s")
        time.sleep(0.05)


def check_results_complete(run: Path, killed: bool = False) -> dict[str, Any]:
    """Every results file in the run folder parses completely; returns state.json. Unless the
    run was just SIGKILLed, no temporary file is left either (a killed run's are removed when
    the next run starts)."""
    from stable_baselines3 import PPO

    assert yaml.safe_load((run / "config.yaml").read_text())["algo"] == "ppo"
    assert json.loads((run / "env.json").read_text())["algo"] == "ppo"
    state = json.loads((run / "state.json").read_text()) if (run / "state.json").is_file() \
        else {}
    if (run / "eval.csv").is_file():
        with open(run / "eval.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        assert rows and all(None not in r and "" not in r.values() for r in rows)
    from washout_gym.agents.checkpoint import read_checkpoint

    for stem in ("last", "best"):
        z = run / f"{stem}.zip"
        if z.is_file():
            with zipfile.ZipFile(z) as zf:
                assert zf.testzip() is None
            assert PPO.load(z, device="cpu").num_timesteps > 0
            # model and normalisation statistics are one file: always of the same step
            assert read_checkpoint(z).stats is not None
    if not killed:
        assert not list(run.glob(".*.tmp-*")), list(run.iterdir())
    return state


def _resume_and_check(run: Path, ckpt_steps: int, total: int) -> None:
    from stable_baselines3 import PPO

    proc = launch("--config", str(run / "config.yaml"), "--resume", "--total-timesteps",
                  str(total))
    out, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, out
    assert f"steps: {PPO.load(run / 'last.zip', device='cpu').num_timesteps}" in out
    final = PPO.load(run / "last.zip", device="cpu").num_timesteps
    assert final >= total > ckpt_steps
    state = check_results_complete(run)
    assert state["num_timesteps"] == final and not state["interrupted"]


def _kill_and_resume(folder: Path, sig: signal.Signals, rng: random.Random) -> None:
    from stable_baselines3 import PPO

    folder.mkdir(parents=True, exist_ok=True)
    cfg = tiny_config(folder, total=100_000)  # far more than it gets to run
    run = folder / "run"
    proc = launch("--config", str(cfg))
    wait_for(run / "last.zip", proc)
    time.sleep(rng.uniform(0.2, 2.5))  # a random point after the first checkpoint
    proc.send_signal(sig)
    out, _ = proc.communicate(timeout=120)
    if sig == signal.SIGINT:
        # Ctrl-C: the run saves last.zip, records the interruption, says how to resume
        assert proc.returncode == 130, out
        assert "--resume" in out, out
    else:
        assert proc.returncode == -signal.SIGKILL
    state = check_results_complete(run, killed=sig == signal.SIGKILL)
    ckpt = PPO.load(run / "last.zip", device="cpu").num_timesteps
    assert ckpt > 0
    if sig == signal.SIGINT:
        assert state["interrupted"] and state["num_timesteps"] == ckpt, (state, ckpt, out)
    else:
        # after a SIGKILL, state.json may lag last.zip (it is written after it), never lead
        # it (it once did, when a validation wrote it between two checkpoints)
        assert state.get("num_timesteps", 0) <= ckpt, (state, ckpt)
    _resume_and_check(run, ckpt, total=ckpt + 64)


@pytest.mark.parametrize("sig, seed", [(signal.SIGINT, 1), (signal.SIGKILL, 2)],
                         ids=["SIGINT", "SIGKILL"])
def test_killed_training_resumes(tmp_path: Path, sig: signal.Signals, seed: int) -> None:
    _kill_and_resume(tmp_path / "a", sig, random.Random(seed))


def test_sigkill_before_first_checkpoint_then_resume_is_a_clear_error(tmp_path: Path) -> None:
    cfg = tiny_config(tmp_path, total=100_000)
    run = tmp_path / "run"
    proc = launch("--config", str(cfg))
    wait_for(run / "env.json", proc)  # set up, not yet trained
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    (run / "last.zip").unlink(missing_ok=True)  # in case it got that far
    proc = launch("--config", str(run / "config.yaml"), "--resume")
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "no checkpoint" in out and "Traceback" not in out


WRITER = textwrap.dedent("""
    import sys
    from washout_gym.agents.io import atomic_write_csv, atomic_write_json, atomic_write_yaml
    out = sys.argv[1]
    rows = [{"i": i, "x": i * 0.5, "tag": "r" * 20} for i in range(20000)]
    n = 0
    print("ready", flush=True)
    while True:
        n += 1
        atomic_write_csv(out + "/table.csv", rows + [{"i": -1, "x": n, "tag": "END"}])
        atomic_write_json(out + "/state.json", {"n": n, "rows": rows[:3000], "end": True})
        atomic_write_yaml(out + "/conf.yaml", {"n": n, "rows": rows[:2000], "end": True})
""")


def test_atomic_writers_survive_sigkill_at_random_moments(tmp_path: Path) -> None:
    rng = random.Random(0)
    script = tmp_path / "writer.py"
    script.write_text(WRITER, encoding="utf-8")
    for _ in range(6):
        proc = subprocess.Popen([sys.executable, str(script), str(tmp_path)],
                                stdout=subprocess.PIPE, text=True)
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.05, 0.6))
        proc.kill()
        proc.wait(timeout=30)
        if (tmp_path / "table.csv").is_file():
            with open(tmp_path / "table.csv", newline="") as fh:
                rows = list(csv.DictReader(fh))
            assert len(rows) == 20001 and rows[-1]["tag"] == "END"
        if (tmp_path / "state.json").is_file():
            assert json.loads((tmp_path / "state.json").read_text())["end"] is True
        if (tmp_path / "conf.yaml").is_file():
            assert yaml.safe_load((tmp_path / "conf.yaml").read_text())["end"] is True
    assert (tmp_path / "table.csv").is_file()
