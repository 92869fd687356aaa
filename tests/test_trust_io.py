"""Crash safety of the writers (envs/util/io.py): temporary files of a killed writer are removed on
the next write, a live writer's are not, a run folder is used by one training at a time, a
write that must not replace a file never does (also one that appeared meanwhile)."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from washout_gym.envs.util.errors import CheckpointError
from washout_gym.envs.util.io import (
    atomic_path,
    atomic_write_bytes,
    atomic_write_json,
    exclusive_lock,
    remove_stale_temps,
)

HANG = textwrap.dedent("""
    import sys, time
    from washout_gym.envs.util.io import atomic_path
    with atomic_path(sys.argv[1]) as tmp:
        tmp.write_text("half")
        print(tmp, flush=True)
        time.sleep(600)
""")


def _writer(tmp_path: Path, target: Path) -> tuple[subprocess.Popen[str], Path]:
    script = tmp_path / "hang.py"
    script.write_text(HANG)
    proc = subprocess.Popen([sys.executable, str(script), str(target)], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout is not None
    return proc, Path(proc.stdout.readline().strip())


def test_a_killed_writers_temp_is_removed_a_live_ones_kept(tmp_path: Path) -> None:
    target = tmp_path / "state.json"
    proc, tmp = _writer(tmp_path, target)
    try:
        assert tmp.is_file() and tmp.name.startswith(".state.json.tmp-")
        old = time.time() - 60
        os.utime(tmp, (old, old))
        assert remove_stale_temps(tmp_path) == []  # its writer holds the lock
        atomic_write_json(target, {"a": 1})
        assert tmp.is_file()
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert tmp.is_file()  # a SIGKILL leaves it behind ...
    os.utime(tmp, (old, old))
    atomic_write_json(target, {"a": 2})  # ... and the next write of the target removes it
    assert not tmp.exists() and not list(tmp_path.glob(".*.tmp-*"))
    assert target.read_text().strip().endswith("}")


def test_young_temps_are_left_alone(tmp_path: Path) -> None:
    young = tmp_path / ".x.json.tmp-abc.json"
    young.write_text("?")
    assert remove_stale_temps(tmp_path) == []  # might be a writer that has not locked yet
    assert remove_stale_temps(tmp_path, min_age_s=0.0) == [young]


def test_one_training_per_run_folder(tmp_path: Path) -> None:
    from washout_gym.train.learning.training import read_train_config, train

    run = tmp_path / "run"
    cfg = read_train_config({
        "algo": "ppo", "total_timesteps": 32, "n_envs": 2, "output": str(run),
        "env": {"config": "env/spms.yaml",
                "overrides": {"scenarios": {"names": ["steps-surge-s0"]},
                              "max_episode_steps": 4}},
        "hyperparameters": {"n_steps": 16, "batch_size": 32}})
    with exclusive_lock(run / ".lock"):
        with pytest.raises(CheckpointError, match="in use by another washout-gym process"):
            train(cfg, progress=False)
    assert train(cfg, progress=False).num_timesteps >= 32


def test_csv_numpy_floats_are_written_as_numbers(tmp_path) -> None:
    import csv

    import numpy as np

    from washout_gym.envs.util.io import atomic_write_csv

    p = tmp_path / "x.csv"
    atomic_write_csv(p, [{"a": np.float64(0.25), "b": 1.5, "c": "s"}])
    row = next(csv.DictReader(p.open()))
    assert float(row["a"]) == 0.25 and float(row["b"]) == 1.5 and row["c"] == "s"


@pytest.mark.parametrize("hard_links", [True, False])
def test_no_replace_write_never_replaces_a_file(tmp_path: Path, monkeypatch,
                                                hard_links: bool) -> None:
    """``atomic_path(replace=False)`` publishes the complete file only where none is: a target
    that exists, or appears while the body writes (the race, made here deterministically), is
    FileExistsError and keeps its bytes; no temporary file is left. Without hard links
    (``os.link`` fails as on FAT) the O_EXCL reservation refuses it the same way."""
    import washout_gym.envs.util.io as wio

    if not hard_links:
        def no_link(src: object, dst: object) -> None:
            raise OSError(errno.EPERM, "Operation not permitted")

        monkeypatch.setattr(wio.os, "link", no_link)
    target = tmp_path / "out.csv"
    assert atomic_write_bytes(target, b"first\n", replace=False).read_bytes() == b"first\n"
    assert os.stat(target).st_nlink == 1
    with pytest.raises(FileExistsError):
        atomic_write_bytes(target, b"second\n", replace=False)
    other = tmp_path / "other.csv"
    with pytest.raises(FileExistsError):
        with atomic_path(other, replace=False) as tmp:
            tmp.write_bytes(b"mine\n")
            other.write_bytes(b"theirs\n")  # another process, between check and publish
    assert target.read_bytes() == b"first\n" and other.read_bytes() == b"theirs\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.csv", "out.csv"]
    assert atomic_write_bytes(target, b"third\n").read_bytes() == b"third\n"  # replace=True
