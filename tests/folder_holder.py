"""Another process holding a folder's washout-gym lock (:func:`washout_gym.envs.util.io.
folder_in_use`), for the tests of commands that must refuse a busy output folder."""

from __future__ import annotations

import contextlib
import multiprocessing
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def _hold(folder: str, ready: Any, done: Any) -> None:
    from washout_gym.envs.util.io import folder_in_use

    with folder_in_use(folder, "output folder", RuntimeError):
        ready.set()
        done.wait(timeout=60)


@contextlib.contextmanager
def folder_held(folder: Path | str) -> Iterator[None]:
    """A forked process holds ``folder``'s lock from entry (once it has it) to exit."""
    ctx = multiprocessing.get_context("fork")
    ready, done = ctx.Event(), ctx.Event()
    holder = ctx.Process(target=_hold, args=(str(folder), ready, done))
    holder.start()
    try:
        assert ready.wait(timeout=30), "the holder did not take the lock within 30 s"
        yield
    finally:
        done.set()
        holder.join(timeout=30)
