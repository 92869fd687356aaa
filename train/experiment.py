"""The agents folder of an experiment (``washout-gym experiment``): copies of the agents it
evaluated, so that the report's folder holds everything needed to evaluate them again.

A trained SB3 run is copied as a folder (:func:`copy_sb3_run`); the tuned vector and the oracle
are single files the command copies itself.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

from washout_gym.agents.io import atomic_write_json


def relative(p: str | Path) -> str:
    """``p`` relative to the working directory (how ``agents.txt`` names the copies)."""
    return os.path.relpath(p, Path.cwd())


def copy_sb3_run(run_dir: Path, dest: Path) -> Path:
    """Copy a trained run into the folder ``dest``: its checkpoint (``best.zip``, else
    ``last.zip``) as ``best.zip``, its VecNormalize statistics and ``env.json``.

    A washout file the env names as its ``reference`` (a residual learner's tuned set) is copied
    too, as ``reference_washout.yaml``, and the copied ``env.json`` points at it (the bytes are
    the same, so the SHA-256 recorded for it still holds). Returns ``dest``.
    """
    from washout_gym.agents.sb3 import resolve_checkpoint, vecnormalize_path

    ckpt = resolve_checkpoint(run_dir)
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(ckpt, dest / "best.zip")
    vn = vecnormalize_path(ckpt)
    if vn.is_file():
        shutil.copyfile(vn, vecnormalize_path(dest / "best.zip"))
    side = run_dir / "env.json"
    if side.is_file():
        meta = json.loads(side.read_text(encoding="utf-8"))
        ov: dict[str, Any] = (meta.get("env") or {}).get("overrides") or {}
        ref = ov.get("reference")
        if isinstance(ref, str) and Path(ref).is_file():
            shutil.copyfile(ref, dest / "reference_washout.yaml")
            ov["reference"] = relative(dest / "reference_washout.yaml")
        atomic_write_json(dest / "env.json", meta)
    return dest
