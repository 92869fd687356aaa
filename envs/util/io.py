"""Atomic file writes: every results file, checkpoint, cache entry and recording washout-gym
writes goes through here.

A file is written to a temporary file in the same folder (``.<name>.tmp-<random><suffix>``),
flushed to disk (``fsync``), moved over the target with :func:`os.replace` (atomic on POSIX and
Windows) and the folder is synced, so a reader, or a run interrupted by Ctrl-C, SIGKILL or a
power cut, sees either the old file or the complete new one, never half a file.

A write that must not replace a file (``atomic_path(..., replace=False)``: an export that was
told the target did not exist) publishes the temporary file with a hard link instead
(:func:`os.link` fails if the target exists), so a file that appeared after the check is an
error, never silently replaced (:func:`_publish_new`, also the fallback without hard links).

While a temporary file is being written its writer holds an exclusive ``flock`` on it. A
temporary file left behind by a killed writer (its lock died with the process) is removed the
next time the same target is written, or by :func:`remove_stale_temps`.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import glob
import io
import json
import os
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import yaml

try:  # POSIX; elsewhere stale temporary files are recognised by age alone
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

TEMP_MARK = ".tmp-"
"""Part of every temporary file name: ``.<target name>.tmp-<random><suffix>``."""

STALE_AFTER_S = 2.0
"""A temporary file younger than this is never removed (its writer may not hold its lock yet).
Without ``flock`` (Windows) a temporary file is stale after an hour."""


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str | None = None,
                replace: bool = True) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success sync it and move it over ``path``.

    ``suffix``: the temporary file's suffix (default: the target's, e.g. ``.zip``, which SB3
    and matplotlib need to pick their format). On an exception (also KeyboardInterrupt) the
    temporary file is removed and the target is left untouched. ``replace=False``: an existing
    ``path`` is never replaced, also one that appeared while the body ran: the complete file is
    published only where no file is (:func:`_publish_new`), else :class:`FileExistsError`,
    the temporary file removed and ``path`` left as it is.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(target.parent, target.name)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}{TEMP_MARK}",
                                    suffix=suffix or target.suffix, dir=target.parent)
    tmp = Path(tmp_name)
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        # mkstemp creates the file 0600; give the result the permissions a plain open() would
        os.chmod(tmp, 0o666 & ~_umask())
        yield tmp
        os.fsync(fd)  # the same file (inode) the body wrote through its own handle
        if replace:
            os.replace(tmp, target)
        else:
            _publish_new(tmp, target)
        _fsync_dir(target.parent)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    finally:
        os.close(fd)


_NO_HARD_LINKS = frozenset({errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.ENOSYS,
                            errno.EXDEV})
"""What :func:`os.link` fails with on a filesystem without hard links (FAT, some FUSE and
network filesystems)."""


def _publish_new(tmp: Path, target: Path) -> None:
    """Give the complete file ``tmp`` the name ``target`` unless a file of that name exists:
    then :class:`FileExistsError` and ``target`` is not touched (the caller removes ``tmp``).

    A hard link (:func:`os.link`) is both atomic and exclusive: ``target`` appears complete or
    not at all, and a file another process created first is never replaced; ``tmp`` is then
    unlinked (one left behind is removed later as any stale temporary file). Where the
    filesystem has no hard links, ``target`` is reserved instead by creating it empty with
    ``O_CREAT | O_EXCL`` (which fails just as exclusively when it exists) and ``tmp`` is moved
    over that reservation: an existing file is still never replaced, but for that instant a
    reader can see ``target`` empty, and a writer that replaces files on purpose (an export
    with ``--overwrite``) in the same instant would be replaced in turn."""
    try:
        os.link(tmp, target)
    except FileExistsError:
        raise
    except OSError as exc:
        if exc.errno not in _NO_HARD_LINKS:
            raise
        os.close(os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666 & ~_umask()))
        try:
            os.replace(tmp, target)
        except BaseException:
            with contextlib.suppress(OSError):
                target.unlink()  # our own empty reservation
            raise
        return
    with contextlib.suppress(OSError):
        tmp.unlink()


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (POSIX; a no-op where folders cannot be opened)."""
    try:
        dfd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)


def remove_stale_temps(folder: str | Path, target_name: str | None = None,
                       min_age_s: float = STALE_AFTER_S) -> list[Path]:
    """Remove the temporary files in ``folder`` (of ``target_name`` only, if given) whose
    writer is gone: unlocked and older than ``min_age_s`` (0 is safe for a caller that holds
    the folder's own lock, so no writer can be starting there). Returns what was removed."""
    folder = Path(folder)
    pattern = f".{glob.escape(target_name)}{TEMP_MARK}*" if target_name else \
        f".*{TEMP_MARK}*"
    removed: list[Path] = []
    now = time.time()
    try:
        candidates = list(folder.glob(pattern))
    except OSError:
        return removed
    for p in candidates:
        try:
            age = now - p.stat().st_mtime
            if age < min_age_s or (fcntl is None and age < 3600.0):
                continue
            if fcntl is not None:
                with open(p, "rb") as fh:
                    try:
                        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                    except OSError:
                        continue  # a live writer holds it
                    p.unlink()
            else:  # pragma: no cover - Windows
                p.unlink()
            removed.append(p)
        except OSError:
            continue
    return removed


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | Path, data: bytes, replace: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically (``replace=False``: never over an existing file,
    :class:`FileExistsError` instead; :func:`atomic_path`)."""
    with atomic_path(path, replace=replace) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, data: Any) -> Path:
    """Write ``data`` as indented JSON atomically."""
    return atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def atomic_write_yaml(path: str | Path, data: Any, header: str = "") -> Path:
    """Write ``data`` as YAML (block style, key order kept) atomically."""
    body = yaml.safe_dump(data, sort_keys=False, default_flow_style=False)
    return atomic_write_text(path, header + body)


def atomic_write_csv(path: str | Path, rows: Sequence[Mapping[str, Any]],
                     fieldnames: Sequence[str] | None = None) -> Path:
    """Write ``rows`` (dicts) as CSV atomically; columns are ``fieldnames`` or the union of
    the rows' keys in first-seen order."""
    if fieldnames is None:
        seen: dict[str, None] = {}
        for r in rows:
            for k in r:
                seen.setdefault(k, None)
        fieldnames = list(seen)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(fieldnames), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _csv_value(r.get(k, "")) for k in fieldnames})
    return atomic_write_text(path, buf.getvalue())


def _csv_value(v: Any) -> Any:
    if isinstance(v, float):              # np.float64 too: its repr is "np.float64(...)"
        return repr(float(v))
    return v


def atomic_save_figure(fig: Any, path: str | Path, dpi: int = 110) -> Path:
    """Save a matplotlib figure atomically (PNG by the target's suffix)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=Path(path).suffix.lstrip(".") or "png",
                    bbox_inches="tight")
    return Path(path)


@contextlib.contextmanager
def exclusive_lock(path: str | Path, blocking: bool = True) -> Iterator[IO[bytes] | None]:
    """Hold an exclusive ``flock`` on the lock file ``path`` (created if missing) for the
    duration of the block. With ``blocking=False`` yields None at once when another process
    holds it. The lock dies with the process, so a killed holder never blocks anyone. A lock
    file its holder removed (a failed :func:`folder_in_use` removes the one it created) is
    never held: a lock taken on a file that is no longer at ``path`` is let go and taken
    again on the file that is."""
    fh = _locked_file(Path(path), blocking)
    if fh is None:
        yield None
        return
    try:
        yield fh
    finally:
        fh.close()


def _locked_file(p: Path, blocking: bool) -> IO[bytes] | None:
    """The open lock file ``p``, locked (None: ``blocking`` is false and another process holds
    it); see :func:`exclusive_lock`."""
    for _ in range(100):
        p.parent.mkdir(parents=True, exist_ok=True)
        try:
            fh = open(p, "ab")
        except FileNotFoundError:  # its folder was removed meanwhile (a failed run's, empty)
            continue
        if fcntl is None:  # pragma: no cover - Windows
            return fh
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            fh.close()
            return None
        except BaseException:
            fh.close()
            raise
        if _is_file_at(fh, p):
            return fh
        fh.close()  # its holder removed it after we opened it: lock the one at p now
    raise OSError(f"cannot lock {p}: the lock file keeps being removed")


def _is_file_at(fh: IO[bytes], p: Path) -> bool:
    """Whether the open file ``fh`` is the file at ``p`` (not one removed or replaced since)."""
    try:
        a, b = os.fstat(fh.fileno()), os.stat(p)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


_HELD: dict[Path, int] = {}


@contextlib.contextmanager
def folder_in_use(folder: str | Path, what: str, error: type[Exception]) -> Iterator[Path]:
    """Hold ``folder``'s lock file ``.lock`` (created with the folder if missing) for the
    block, so that one writer at a time fills a results or run folder; a folder another
    process holds is ``error`` at once (naming ``what`` and the folder), never a second writer
    interleaving its files with the first's. Re-entrant within a process (an evaluation inside
    a command that already holds the folder).

    A block that fails (any exception, KeyboardInterrupt too) leaves nothing behind that this
    call created: the lock file, if this call created it, is removed, and so are the folder
    and the parent folders it created, as far as they are empty (what the block wrote stays).
    A lock file or folder that was there before is never removed. A run that succeeds keeps
    the lock file (it marks the folder as washout-gym's; :func:`exclusive_lock` copes with
    one removed under it)."""
    p = Path(folder)
    made = _missing_folders(p)
    p.mkdir(parents=True, exist_ok=True)
    key = p.resolve()
    if _HELD.get(key):
        _HELD[key] += 1
        try:
            yield p
        finally:
            _HELD[key] -= 1
        return
    lock = p / ".lock"
    try:
        os.close(os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666 & ~_umask()))
        new_lock = True
    except FileExistsError:
        new_lock = False
    with exclusive_lock(lock, blocking=False) as held:
        if held is None:
            from washout_gym.envs.util.text import show

            raise error(f"{what} {show(p)} is in use by another washout-gym process (its lock "
                        f"file .lock is held); wait for it to finish or choose another folder")
        _HELD[key] = 1
        try:
            yield p
        except BaseException:
            # still holding the lock: no other process can be starting in the folder
            if new_lock and _is_file_at(held, lock):
                with contextlib.suppress(OSError):
                    lock.unlink()
            for d in made:  # innermost first; one that is not empty keeps its parents too
                try:
                    d.rmdir()
                except OSError:
                    break
            raise
        finally:
            del _HELD[key]


def _missing_folders(folder: Path) -> list[Path]:
    """``folder`` and those of its parents that do not exist yet, innermost first: the
    folders ``folder.mkdir(parents=True)`` creates (``..`` and ``.`` entries never listed)."""
    here = folder.absolute()
    made: list[Path] = []
    for q in (here, *here.parents):
        if os.path.lexists(q):
            break
        if q.name not in ("", ".", ".."):
            made.append(q)
    return made


@contextlib.contextmanager
def folder_lock(folder: str | Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on the folder ``folder`` itself (blocking) for the block:
    writers that read, change and replace a file in it (atomically, so the file's inode
    changes) take turns without leaving a lock file behind. POSIX; elsewhere no lock."""
    p = Path(folder)
    p.mkdir(parents=True, exist_ok=True)
    if fcntl is None:  # pragma: no cover - Windows
        yield
        return
    fd = os.open(p, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)
