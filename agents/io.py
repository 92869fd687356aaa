"""Atomic writes of results files and checkpoints.

The writers live in :mod:`washout_gym.envs.util.io` (temporary file, fsync, rename, stale temporary
files removed) and are re-exported here for the training and evaluation code; this module adds
the Stable-Baselines3 model save.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from washout_gym.envs.util.io import (
    atomic_path,
    atomic_save_figure,
    atomic_write_bytes,
    atomic_write_csv,
    atomic_write_json,
    atomic_write_text,
    atomic_write_yaml,
    exclusive_lock,
    remove_stale_temps,
)


def atomic_save_model(model: Any, path: str | Path) -> Path:
    """``model.save`` (Stable-Baselines3) to a temporary ``.zip`` and move it over ``path``."""
    with atomic_path(path, suffix=".zip") as tmp:
        model.save(tmp)
    return Path(path)


__all__ = ["atomic_path", "atomic_save_figure", "atomic_save_model", "atomic_write_bytes",
           "atomic_write_csv", "atomic_write_json", "atomic_write_text", "atomic_write_yaml",
           "exclusive_lock", "remove_stale_temps"]
