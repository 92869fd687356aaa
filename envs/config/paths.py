"""The one path rule of washout-gym: how a path to a file washout-gym reads is resolved.

* ``pkg:NAME`` is the shipped config ``NAME`` (package data ``washout_gym.configs``, the
  repository's ``configs/`` folder), e.g. ``pkg:env/spms.yaml``.
* An absolute path is that file.
* A relative path is relative to its *base*: the folder of the file it is written in (a config,
  a run's ``env.json``), or the working directory for a path given on the command line or in
  code. A relative name with no such file there is the shipped config of that name; one that
  exists in both places (and they are different files) is an error asking for ``./NAME`` or
  ``pkg:NAME``: the working directory, or a file next to a config, never silently replaces a
  shipped config. A path starting with ``./`` or ``../`` means the base only.

Where washout-gym *writes* a path (a run's resolved ``config.yaml``, ``env.json``, an agent
file), it writes ``pkg:NAME`` for shipped configs and otherwise the path relative to the
folder of the file being written, so that results carry no machine-specific paths and can be
moved as a folder. Run metadata adds each file's SHA-256 (:func:`file_sha256`), so a moved or
substituted file is detected when it is read back.

Where washout-gym *records* which config a run was made from (the header comment of a run's
resolved ``config.yaml``, the note of a tuned ``washout.yaml``: words for the reader, not a
path it reads back), it writes :func:`recorded_path`: ``pkg:NAME`` for a shipped config, the
path relative to the working directory when the file lies under it, else the path as the user
gave it (on the command line). A committed or shared output folder then carries no path of
this machine that the user did not type.

Output folders (``output:`` of train and tune configs, ``--output``) are where results go, not
files to read: they are relative to the working directory.
"""

from __future__ import annotations

import hashlib
import os
from importlib import resources
from pathlib import Path

from washout_gym.envs.util.errors import ConfigError, WashoutGymError
from washout_gym.envs.util.text import quote

PKG = "pkg:"
"""Prefix naming a shipped config."""


def config_root() -> Path:
    """The folder of the shipped configs (package data ``washout_gym.configs``)."""
    return Path(str(resources.files("washout_gym.configs")))


def shipped_name(p: Path) -> str | None:
    """``NAME`` if ``p`` is the shipped config ``pkg:NAME``, else None."""
    root = config_root().resolve()
    try:
        rel = p.resolve().relative_to(root)
    except ValueError:
        return None
    return rel.as_posix()


def canonical_path(p: Path) -> str:
    """How a resolved file is named in memory and in messages: ``pkg:NAME`` for a shipped
    config, else its absolute path."""
    name = shipped_name(p)
    return PKG + name if name is not None else str(p.resolve())


def portable_path(p: Path, folder: Path) -> str:
    """How a resolved file is named in a file written into ``folder``: ``pkg:NAME`` for a
    shipped config, else the path relative to ``folder`` (forward slashes)."""
    name = shipped_name(p)
    if name is not None:
        return PKG + name
    try:
        return Path(os.path.relpath(p.resolve(), folder.resolve())).as_posix()
    except ValueError:  # another drive (Windows): no relative path exists
        return str(p.resolve())


def recorded_path(given: str | Path, source: str) -> str:
    """How the config file a run was made from is recorded in the files the run writes (the
    module docstring): ``source`` (its canonical name, :func:`canonical_path`) when it is a
    shipped config or not a file (``<... mapping>``); else its path relative to the working
    directory when it lies under it, else ``given``, the path as the user gave it."""
    if not source or source.startswith(("<", PKG)):
        return source
    try:
        return Path(source).resolve().relative_to(Path.cwd().resolve()).as_posix()
    except (ValueError, OSError):
        return os.fspath(given) if given else source


def source_base(source: str) -> Path | None:
    """The base folder for paths written in the file named ``source`` (a canonical path or
    a ``pkg:`` name); None for a source that is not a file (``<... mapping>``)."""
    if not source or source.startswith("<"):
        return None
    if source.startswith(PKG):
        return (config_root() / source[len(PKG):]).parent
    return Path(source).parent


def resolve_path(path: str | Path, base: Path | None = None, *, what: str = "config file",
                 error: type[WashoutGymError] = ConfigError, where: str = "") -> Path:
    """The file ``path`` names under the rule of the module docstring.

    ``base``: the folder of the file the path is written in (None: the working directory).
    ``where``: prefix of error messages (e.g. ``"env.yaml: key 'sim.spms'"``).
    """
    lead = f"{where}: " if where else ""
    text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
    if not isinstance(text, str) or not text.strip():
        raise error(f"{lead}{what} path must be a non-empty string, got {quote(path)}")
    root = config_root()
    if text.startswith(PKG):
        name = text[len(PKG):]
        p = root / name
        inside = shipped_name(p) is not None and not Path(name).is_absolute()
        if not inside or not p.is_file():
            raise error(f"{lead}{what} {quote(text)}: no shipped config {quote(name)} (the "
                        f"shipped configs are under {root})")
        return p
    p = Path(text).expanduser()
    if p.is_absolute():
        if not p.is_file():
            raise error(f"{lead}{what} {quote(text)} {_missing(p)}")
        return p
    folder = base if base is not None else Path.cwd()
    local = folder / p
    where_local = f"relative to {quote(str(folder))}" if base is not None else \
        f"relative to the working directory {quote(str(folder))}"
    explicit = text.startswith(("./", "../", ".\\", "..\\"))
    if explicit:
        if not local.is_file():
            raise error(f"{lead}{what} {quote(text)} {_missing(local)} ({where_local})")
        return local
    shipped = root / p
    has_local = local.is_file()
    has_shipped = shipped_name(shipped) is not None and shipped.is_file()
    if has_local and has_shipped and not _same(local, shipped):
        raise error(f"{lead}{what} {quote(text)} is ambiguous: both {quote(str(local))} "
                    f"({where_local}) "
                    f"and the shipped config pkg:{p.as_posix()} exist; write "
                    f"'./{p.as_posix()}' for the first or 'pkg:{p.as_posix()}' for the second")
    if has_local:
        return local
    if has_shipped:
        return shipped
    if local.is_dir():
        raise error(f"{lead}{what} {quote(text)} {_missing(local)} ({where_local})")
    raise error(f"{lead}{what} {quote(text)} not found: neither {quote(str(local))} "
                f"({where_local}) nor a shipped config {quote(PKG + p.as_posix())} exists")


def _missing(p: Path) -> str:
    """Why the file ``p`` cannot be read: a folder where a file is expected, or nothing there."""
    return "is a folder, not a file" if p.is_dir() else "not found"


def _same(a: Path, b: Path) -> bool:
    try:
        return a.samefile(b)
    except OSError:
        return False


def file_sha256(p: Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(p, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
