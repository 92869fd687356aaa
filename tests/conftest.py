"""Shared fixtures. Scenario caches go to a per-session temporary folder so tests never touch
the user's cache."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """One scenario cache for the run, shared by pytest-xdist's workers (their base folders
    are siblings; the cache itself is safe for concurrent builders: a lock per entry), so
    each JSBSim flight and resampled bank is made once per run."""
    if "WASHOUT_GYM_CACHE" not in os.environ:
        base = tmp_path_factory.getbasetemp()
        if os.environ.get("PYTEST_XDIST_WORKER"):
            base = base.parent
        cache = base / "washout-cache"
        cache.mkdir(exist_ok=True)
        os.environ["WASHOUT_GYM_CACHE"] = str(cache)


def _renamed_recording(folder: Path, name: str, family: str | None = None,
                       stem: str | None = None) -> Path:
    """The shipped example recording written to ``folder/<stem or name>.csv`` with ``name``
    (and ``family``, or no '# family:' line) in its own header."""
    from washout_gym.envs.config import config_root

    out = []
    for line in (config_root() / "recordings" / "example.csv").read_text().splitlines():
        if line.startswith("# name:"):
            line = f"# name: {name}"
        elif line.startswith("# family:"):
            if family is None:
                continue
            line = f"# family: {family}"
        out.append(line)
    p = folder / f"{stem or name}.csv"
    p.write_text("\n".join(out) + "\n")
    return p


@pytest.fixture
def renamed_recording() -> Callable[..., Path]:
    """Factory: ``renamed_recording(folder, name, family=None, stem=None) -> Path``."""
    return _renamed_recording
