"""The agents folder of an experiment (``washout-gym experiment``): copies of the agents it
evaluated, so that the report's folder holds everything needed to evaluate them again.

A trained SB3 run is copied as a folder (:func:`copy_sb3_run`); the tuned vector and the oracle
are single files the command copies itself.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from washout_gym.envs.util.errors import CheckpointError


def relative(p: str | Path) -> str:
    """``p`` relative to the working directory (how ``agents.txt`` names the copies)."""
    return os.path.relpath(p, Path.cwd())


def copy_sb3_run(run_dir: Path, dest: Path) -> Path:
    """Copy a trained run into the folder ``dest``: its checkpoint (``best.zip``, else
    ``last.zip``; one file holding the model and its normalisation statistics) as
    ``best.zip``, and ``env.json`` rewritten for ``dest``.

    Every file the run's env overrides name that is not a shipped config (a residual learner's
    reference set, an action bank, a shadow parameter set) is copied beside it, named after its
    key (``reference.yaml``, ``action_bank.file.json``, ...), and the new ``env.json`` points at
    the copies with their SHA-256 (:mod:`washout_gym.agents.provenance`), so ``dest`` can be
    moved or committed on its own. Returns ``dest``.
    """
    from washout_gym.agents.sb3 import read_run_env, resolve_checkpoint, write_run_env
    from washout_gym.envs.config.env import map_paths
    from washout_gym.envs.config.paths import PKG, resolve_path
    from washout_gym.envs.util.reading import read_json

    ckpt = resolve_checkpoint(run_dir)
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(ckpt, dest / "best.zip")
    side = run_dir / "env.json"
    if not side.is_file():
        return dest
    meta = read_json(side, "run metadata", CheckpointError)
    names, spec = read_run_env(run_dir)
    if spec is None:
        return dest

    def copy(key: str, value: str) -> str:
        if value.startswith(PKG):
            return value
        src = resolve_path(value)
        target = dest / f"{key}{src.suffix}"
        shutil.copyfile(src, target)
        return str(target.resolve())

    overrides = map_paths(spec["overrides"], copy)
    write_run_env(dest, str(meta.get("algo", "ppo")), names or (),
                  {"config": spec["config"], "overrides": overrides})
    return dest
