"""Recordings into a scenario library, scenarios out of it.

- :func:`import_recording` (``washout-gym scenarios import FILE --into CONFIG``): validate a
  recording and add its entry to ``recordings.files`` of a scenarios config, creating the
  config if needed, so that the file is in that library from then on. The config's text is
  edited in place (its comments and layout are kept), the result is loaded as a library before
  it replaces the file, and the write is atomic; the file keeps its line ends (CRLF or LF)
  and its byte-order mark (:func:`config_text`). Importers into one folder take turns (a lock
  on the folder over the read, check and write), so none loses another's entry; a ``pkg:``
  name, a file inside the installed package, a read-only file and a symbolic link are refused
  (:func:`writable_config`).
- :func:`library_with_recordings` (``washout-gym evaluate --recordings FILE ...``): a scenarios
  config that is an existing one plus some recordings, written into a results folder, so every
  environment of one evaluation flies them like any library scenario.
- :func:`export_scenario` (``washout-gym scenarios export``): a scenario to CSV or NPZ; an
  existing file is replaced only with ``overwrite`` (``--overwrite``, :func:`export_target`),
  and without it the file is published only where none is, so one that appeared after the
  check (another process's) is an error, never replaced (``atomic_path(replace=False)``).

Paths written into a scenarios config are relative to that config file (POSIX separators), as
the library reads them. A recording is validated by the recordings loader
(:func:`~washout_gym.envs.scenarios.read_recording`), like every recording; its family is its
``# family:`` header (default ``recordings``) unless one is given.
"""

from __future__ import annotations

import codecs
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from washout_gym.envs.config.env import SCENARIO_SPLITS
from washout_gym.envs.config.paths import (
    PKG,
    config_root,
    portable_path,
    resolve_path,
    source_base,
)
from washout_gym.envs.scenarios import Scenario, ScenarioLibrary, read_recording
from washout_gym.envs.scenarios.recordings import DEFAULT_MIN_DURATION_S
from washout_gym.envs.util.errors import ConfigError, ScenarioError
from washout_gym.envs.util.io import folder_lock
from washout_gym.envs.util.reading import decode_text, read_bytes
from washout_gym.envs.util.text import quote, show

ENTRY_SPLITS: tuple[str, ...] = SCENARIO_SPLITS
"""Splits a recording entry may be put in (every scenario split)."""

NEW_CONFIG = """\
# Scenario library of washout-gym recordings, made by `washout-gym scenarios import`
# (format: docs/recordings.md; paths are relative to this file). Use it as an env config's
# scenarios.config, or add more with `washout-gym scenarios import FILE --into {name}`.
name: {stem}
description: recordings imported with washout-gym scenarios import
library_seed: 0
synthetic_dt_s: 0.01
recordings:
  min_duration_s: {min_duration:g}
  files:
{entry_line}
aircraft: {{}}
families: {{}}
"""


@dataclass(frozen=True)
class ImportResult:
    """What :func:`import_recording` did: the validated scenario, the config written, whether
    it was created, and the entry added to its ``recordings.files``."""

    scenario: Scenario
    config: Path
    created: bool
    entry: dict[str, str]


def _relative(path: Path, folder: Path) -> str:
    """How ``path`` is written in a file in ``folder``: the path rule's portable form
    (``pkg:NAME`` for a shipped file, else relative to ``folder``)."""
    return portable_path(path, folder)


def _flow(entry: dict[str, str]) -> str:
    """``{path: a.csv, split: heldout}`` as one YAML flow mapping (values quoted if needed)."""
    text = yaml.safe_dump(entry, default_flow_style=True, sort_keys=False, width=10**6).strip()
    return text


def _recording_paths(lib: ScenarioLibrary) -> dict[Path, str]:
    """Resolved path -> scenario name of every recording file of a library."""
    out = {}
    for n in lib.names():
        e = lib.entry(n)
        if e.path is not None:
            out[Path(e.path).resolve()] = n
    return out


def import_recording(file: str | Path, into: str | Path, split: str = "heldout",
                     name: str | None = None, family: str | None = None) -> ImportResult:
    """Validate the recording ``file`` and add it to the scenarios config ``into`` (a path;
    created with only this recording if it does not exist) in ``split``.

    The entry names the scenario (``name``, else the file's ``# name:`` header or its stem);
    ``family`` is written only when given (else the file's ``# family:`` header counts).
    A name the library already has, or a file already in it, is a :class:`ScenarioError`;
    nothing is written then.
    """
    if split not in ENTRY_SPLITS:
        raise ScenarioError(f"--split {quote(split)} is not allowed; expected one of "
                            f"{list(ENTRY_SPLITS)}")
    src = Path(file)
    target = writable_config(into)
    # one importer at a time per folder: the read, the check and the write under one lock
    # (on the config's folder, which outlives the config's atomic replacement), so concurrent
    # imports never lose an entry
    with folder_lock(target.parent if str(target.parent) else Path(".")):
        return _import_locked(src, target, split, name, family)


def writable_config(into: str | Path, flag: str = "--into") -> Path:
    """The file ``into`` (the scenarios config ``--into`` names, or an export's target), if
    washout-gym may write it: a path (not ``pkg:NAME``), outside the installed package (its
    shipped configs and modules), not a symbolic link, and, if it exists, a regular file that
    is not read-only; else a :class:`ScenarioError` (naming the option ``flag``) saying why and
    what to do."""
    text = str(into)
    if text.startswith(PKG):
        raise ScenarioError(f"{flag} {quote(text)}: a shipped config (pkg:NAME) is never "
                            f"written; give the path of a config of your own (created if "
                            f"missing), e.g. --into my_scenarios.yaml")
    target = Path(into)
    if target.is_symlink():
        raise ScenarioError(f"{flag} {show(target)} is a symbolic link (to "
                            f"{show(os.readlink(target))}); refused rather than replace the "
                            f"link by a file: give the file it points to")
    real = target.resolve()
    for root in installed_roots():
        if real == root or root in real.parents:
            raise ScenarioError(f"{flag} {show(target)} is inside the installed washout-gym "
                                f"package ({show(root)}), whose shipped library must stay as "
                                f"released; give a config of your own outside it")
    if target.exists():
        if not target.is_file():
            raise ScenarioError(f"{flag} {show(target)} is not a file")
        # read-only for its user, or for everyone (root may write anything: the mode says
        # what its owner meant)
        if not os.access(target, os.W_OK) or not target.stat().st_mode & 0o222:
            raise ScenarioError(f"{flag} {show(target)} is read-only; refused rather than "
                                f"replace it (make it writable first if it is meant to "
                                f"change)")
    folder = target.parent if str(target.parent) else Path(".")
    if folder.exists() and not os.access(folder, os.W_OK | os.X_OK):
        raise ScenarioError(f"{flag} {show(target)}: its folder {show(folder)} is not "
                            f"writable")
    return target


def installed_roots() -> list[Path]:
    """The folders of the installed washout-gym package: its shipped configs and its modules
    (with an editable install, the repository's ``configs/``, ``envs/``, ``agents/``,
    ``train/``)."""
    import importlib

    roots = [config_root().resolve()]
    for mod in ("washout_gym.envs", "washout_gym.agents", "washout_gym.train"):
        roots.append(Path(importlib.import_module(mod).__file__ or ".").resolve().parent)
    return roots


def _import_locked(src: Path, target: Path, split: str, name: str | None,
                   family: str | None) -> ImportResult:
    created = not target.exists()
    lib = None if created else ScenarioLibrary.from_config(target)
    min_dur = DEFAULT_MIN_DURATION_S if lib is None else lib.min_duration_s
    sc = read_recording(src, min_duration_s=min_dur, name=name, family=family)
    if lib is not None:
        present = _recording_paths(lib).get(src.resolve())
        if present is not None:
            raise ScenarioError(f"{src} is already in {target} (as scenario {present!r}); "
                                f"nothing changed")
        if sc.name in lib:
            other = lib.entry(sc.name)
            raise ScenarioError(f"{target} already has a scenario named {sc.name!r} (family "
                                f"{other.family!r}); import the file under another name with "
                                f"--name NAME (or change its '# name:' line)")
    entry = {"path": _relative(src, target.parent), "split": split, "name": sc.name}
    if family is not None:
        entry["family"] = family
    if created:
        text = NEW_CONFIG.format(name=target.name, stem=target.stem or "recordings",
                                 min_duration=min_dur, entry_line=f"    - {_flow(entry)}")
    else:
        text, newline, bom = config_text(target)
        text = add_files_entry(text, entry, str(target))
        text = ("\ufeff" if bom else "") + text.replace("\n", newline)
    _write_checked(target, text, sc.name)
    return ImportResult(sc, target, created, entry)


_LINE_END = re.compile(r"\r\n?|\n")


def config_text(path: Path) -> tuple[str, str, bool]:
    r"""The text of the config file ``path`` (the strict reader's limits and UTF-8 check) with
    ``\n`` line ends, the file's line end (its first one: ``\r\n``, ``\r`` or ``\n``) and
    whether it starts with a byte-order mark, so that an edit written back with
    them changes no other byte (a file of mixed line ends gets its first one throughout)."""
    data = read_bytes(path, "config file", ConfigError, config=True)
    text = decode_text(data, str(path), "config file", ConfigError)  # the BOM dropped
    first = _LINE_END.search(text)
    return (_LINE_END.sub("\n", text), first.group() if first else "\n",
            data.startswith(codecs.BOM_UTF8))


def _write_checked(target: Path, text: str, name: str) -> None:
    """Write ``text`` over ``target`` atomically once it loads as a library holding ``name``
    (relative paths resolve the same: the temporary file is in the same folder); an existing
    file keeps its permissions."""
    from washout_gym.envs.util.io import atomic_path

    mode = target.stat().st_mode & 0o7777 if target.exists() else None
    with atomic_path(target) as tmp:
        tmp.write_bytes(text.encode("utf-8"))  # as it stands: no newline translation
        if mode is not None:
            os.chmod(tmp, mode)
        try:
            lib = ScenarioLibrary.from_config(tmp)
        except (ConfigError, ScenarioError) as exc:
            raise ScenarioError(f"{target}: the config with the new entry does not load "
                                f"({exc}); nothing changed") from exc
        if name not in lib:
            raise ScenarioError(f"{target}: the new entry {name!r} is not in the library "
                                f"after writing it; nothing changed")


def _key_node(mapping: yaml.MappingNode, key: str) -> tuple[yaml.Node, yaml.Node] | None:
    for k, v in mapping.value:
        if isinstance(k, yaml.ScalarNode) and k.value == key:
            return k, v
    return None


def _line_end(text: str, index: int) -> int:
    """Index just past the end of the line holding ``index`` (past its newline)."""
    nl = text.find("\n", index)
    return len(text) if nl < 0 else nl + 1


def add_files_entry(text: str, entry: dict[str, str], source: str = "<config>") -> str:
    """``text`` (a scenarios config) with ``entry`` appended to ``recordings.files``, keeping
    everything else as written (comments included). ``recordings`` and ``files`` are added
    when missing; a flow-style list (``files: []``) is rewritten in flow style."""
    try:
        root = yaml.compose(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: not valid YAML: {exc}") from exc
    if not isinstance(root, yaml.MappingNode):
        raise ConfigError(f"{source}: the top level must be a mapping of keys to values")
    item = _flow(entry)
    if not text.endswith("\n"):
        text += "\n"
    rec = _key_node(root, "recordings")
    if rec is None:
        return f"{text}recordings:\n  files:\n    - {item}\n"
    rec_key, rec_val = rec
    if isinstance(rec_val, yaml.ScalarNode) and rec_val.tag.endswith(":null"):
        at = _line_end(text, rec_key.end_mark.index)
        head = text[:rec_val.start_mark.index].rstrip(" ") if rec_val.start_mark.line == \
            rec_key.end_mark.line else text[:at]
        if not head.endswith("\n"):
            head += "\n"
        return f"{head}  files:\n    - {item}\n{text[at:]}"
    if not isinstance(rec_val, yaml.MappingNode):
        raise ConfigError(f"{source}: key 'recordings': expected a mapping with a 'files' list")
    if rec_val.flow_style:
        data = yaml.safe_load(text[rec_val.start_mark.index:rec_val.end_mark.index]) or {}
        data.setdefault("files", []).append(entry)
        new = yaml.safe_dump(data, default_flow_style=True, sort_keys=False,
                             width=10**6).strip()
        return text[:rec_val.start_mark.index] + new + text[rec_val.end_mark.index:]
    files = _key_node(rec_val, "files")
    if files is None:
        first_key = rec_val.value[0][0]
        indent = " " * first_key.start_mark.column
        at = _line_end(text, rec_key.end_mark.index)
        return f"{text[:at]}{indent}files:\n{indent}  - {item}\n{text[at:]}"
    files_key, seq = files
    if isinstance(seq, yaml.ScalarNode) and seq.tag.endswith(":null"):
        indent = " " * files_key.start_mark.column
        at = _line_end(text, files_key.end_mark.index)
        line_start = text.rfind("\n", 0, files_key.start_mark.index) + 1
        return (f"{text[:line_start]}{indent}files:\n{indent}  - {item}\n{text[at:]}")
    if not isinstance(seq, yaml.SequenceNode):
        raise ConfigError(f"{source}: key 'recordings.files': expected a list of "
                          f"{{path, split[, name, family]}}")
    if seq.flow_style or not seq.value:
        items = [text[n.start_mark.index:n.end_mark.index] for n in seq.value] + [item]
        return (text[:seq.start_mark.index] + "[" + ", ".join(items) + "]"
                + text[seq.end_mark.index:])
    first = seq.value[0]
    dash = text.rfind("-", 0, first.start_mark.index)
    indent = " " * (dash - (text.rfind("\n", 0, dash) + 1))
    last = seq.value[-1]
    end = last.end_mark.index
    at = end if last.end_mark.column == 0 else _line_end(text, end - 1)
    return f"{text[:at]}{indent}- {item}\n{text[at:]}"


# ---------------------------------------------------------------------------------------------
# A library plus recordings, for one evaluation
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RecordingsLibrary:
    """A scenarios config = ``base`` + recordings, written to ``config``; ``names`` are the
    recordings' scenario names (in the order given) and ``families`` their families."""

    config: Path
    base: str
    names: tuple[str, ...]
    families: dict[str, str]


def library_with_recordings(base_config: str, files: Sequence[str | Path], folder: str | Path,
                            split: str = "heldout") -> RecordingsLibrary:
    """Write ``folder/scenarios.yaml``: the scenarios config ``base_config`` (a path or a
    shipped name) with every recording of ``files`` added to ``split``, each one scenario
    named by its ``# name:`` header (else its file stem), its family from its ``# family:``
    header (else ``recordings``). Each file is validated as any recording; a file the base
    library already lists is flown as its entry; a name the base library already has, or two
    files of one name, is a :class:`ScenarioError`.
    """
    from washout_gym.envs.config import load_yaml
    from washout_gym.envs.util.io import atomic_path

    if not files:
        raise ScenarioError("no recording files given")
    base = ScenarioLibrary.from_config(base_config)
    data, src = load_yaml(base_config)
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    target = out / "scenarios.yaml"
    base_dir = source_base(src)
    rec = dict(data.get("recordings") or {})
    entries = []
    for item in rec.get("files") or []:
        moved = dict(item)
        moved["path"] = _relative(resolve_path(str(moved["path"]), base_dir, what="recording",
                                               error=ScenarioError, where=src), out)
        entries.append(moved)
    names: list[str] = []
    families: dict[str, str] = {}
    seen: dict[str, Path] = {}
    known = _recording_paths(base)
    for f in files:
        p = Path(f)
        sc = read_recording(p, min_duration_s=base.min_duration_s)
        if p.resolve() in known:  # a recording of the library itself: fly its entry
            name = known[p.resolve()]
            names.append(name)
            families[name] = base.entry(name).family
            continue
        if sc.name in base:
            raise ScenarioError(f"{p}: the recording is named {sc.name!r} (its '# name:' "
                                f"line or file stem), a scenario the library {src} already "
                                f"has; rename the file or change its '# name:' line")
        if sc.name in seen:
            raise ScenarioError(f"{p} and {seen[sc.name]} are both named {sc.name!r}; rename "
                                f"one (its '# name:' line or file stem)")
        seen[sc.name] = p
        entries.append({"path": _relative(p, out), "split": split, "name": sc.name,
                        "family": sc.family})
        names.append(sc.name)
        families[sc.name] = sc.family
    rec["files"] = entries
    data["recordings"] = rec
    header = (f"# {base_config} with the recordings of one evaluation (washout-gym evaluate "
              f"--recordings); paths relative to this file\n")
    text = header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
        check = ScenarioLibrary.from_config(tmp)
        for n in names:
            if check.entry(n).family != families[n]:  # pragma: no cover - a library bug
                raise ScenarioError(f"{n}: family {check.entry(n).family!r} in the library, "
                                    f"{families[n]!r} in the file")
    return RecordingsLibrary(target, src, tuple(names), families)


# ---------------------------------------------------------------------------------------------
# Export
# ---------------------------------------------------------------------------------------------


def export_target(path: str | Path, overwrite: bool = False) -> Path:
    """The file ``path`` an export may write: a ``.csv`` or ``.npz`` name that
    :func:`writable_config` allows (never into the package, a link or a read-only file) and,
    unless ``overwrite``, no file yet (an existing one, a user's own recording say, is never
    replaced silently); else a :class:`ScenarioError` naming it."""
    out = writable_config(path, "export target")
    if out.suffix.lower() not in (".csv", ".npz"):
        raise ScenarioError(f"{show(out)}: export to .csv or .npz (got "
                            f"{out.suffix or 'no suffix'!r})")
    if out.exists() and not overwrite:
        raise ScenarioError(f"export target {show(out)} already exists; nothing was written. "
                            f"Export to another FILE, or replace it with --overwrite "
                            f"(overwrite=True)")
    return out


def export_scenario(sc: Scenario, path: str | Path, *, dt: float | None = None,
                    as_recording: bool = False, name: str | None = None,
                    family: str | None = None, digits: int = 17,
                    overwrite: bool = False) -> tuple[Scenario, Path]:
    """Write ``sc`` to ``path`` (``.csv`` in the recording format, or ``.npz``, atomically),
    resampled to ``dt`` [s] if given; ``as_recording`` writes it as a user recording (source
    ``file``, family ``recordings``, params naming where it came from); ``name`` / ``family``
    replace the scenario's. An existing ``path`` is a :class:`ScenarioError` unless
    ``overwrite`` (:func:`export_target`), also one created while the scenario was being
    written (that file is left as it is). Returns what was written."""
    out = export_target(path, overwrite)
    origin = sc.name
    if dt is not None:
        sc = sc.resample(dt)
    if as_recording:
        sc = sc.replace(source="file", family="recordings",
                        params={"exported_from": origin, "dt_s": sc.dt,
                                "aircraft": sc.params.get("model", "")})
    if name:
        sc = sc.replace(name=name)
    if family:
        sc = sc.replace(family=family)
    try:
        if out.suffix.lower() == ".csv":
            sc.to_csv(out, digits=digits, replace=overwrite)
        else:
            sc.to_npz(out, replace=overwrite)
    except FileExistsError:
        raise ScenarioError(f"export target {show(out)} appeared while the scenario was being "
                            f"written (another process created it after it was checked); it "
                            f"was left as it is and nothing was written. Export to another "
                            f"FILE, or replace it with --overwrite (overwrite=True)") from None
    return sc, out
