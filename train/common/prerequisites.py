"""What one command needs that another command makes, and errors that name both.

Three things are made by one command and used by another:

- a **tuned set**: ``best.json`` (the static agent) and ``washout.yaml`` (the same vector as a
  washout parameter file, usable as an env config's ``reference``), written by
  ``washout-gym tune --config TUNE.yaml`` into the tune config's ``output`` folder, by
  ``washout-gym experiment`` into ``<runs>/tuned``, and (``washout.yaml`` alone) by
  ``washout-gym tune --export-washout BEST_JSON``;
- a **trained model**: a run folder with ``best.zip`` / ``last.zip``, written by
  ``washout-gym train --config TRAIN.yaml`` into the train config's ``output`` folder;
- a **checkpoint to resume**: that run folder's ``last.zip``.

When one is missing, :class:`MissingPrerequisite` (a :class:`ConfigError`) says which key or
option refers to which file, where it was looked for, and the command that makes it: for a
path that is the ``output`` of a shipped tune / train config, that config; otherwise the
shipped default config with ``--output`` set to make exactly that path.

Paths of run outputs in the shipped configs (``output``, and a residual config's
``reference``) are relative to the working directory, like every output path; a command run
from elsewhere takes the file as an option (``washout-gym train --reference PATH``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import yaml

from washout_gym.envs.config import config_root
from washout_gym.envs.util.errors import ConfigError

DEFAULT_TUNE_CONFIG = "tune/spms.yaml"
DEFAULT_TRAIN_CONFIG = "train/ppo.yaml"
TUNED_FILES = ("best.json", "washout.yaml")


class MissingPrerequisite(ConfigError):
    """A file another command makes does not exist (the message names that command)."""


def _norm(path: str | Path) -> Path:
    p = Path(path)
    return Path(*p.parts) if not p.is_absolute() else p


def shipped_outputs(kind: str) -> dict[Path, str]:
    """``output`` folder -> shipped config name (e.g. ``tune/spms.yaml``) of the shipped
    ``kind`` configs (``tune`` or ``train``); configs without a readable ``output`` are
    skipped."""
    out: dict[Path, str] = {}
    for p in sorted((config_root() / kind).glob("*.yaml")):
        try:
            data = yaml.safe_load(p.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError):  # pragma: no cover - shipped files parse
            continue
        if isinstance(data, dict) and isinstance(data.get("output"), str):
            out.setdefault(_norm(data["output"]), f"{kind}/{p.name}")
    return out


def tune_command_for(path: str | Path) -> str:
    """The command that writes the tuned-set file ``path`` (``best.json`` or
    ``washout.yaml``; another name is taken as a folder's ``washout.yaml``)."""
    p = _norm(path)
    folder = p.parent if p.name in TUNED_FILES else p
    config = shipped_outputs("tune").get(folder)
    if config is not None:
        return f"washout-gym tune --config {config}"
    return f"washout-gym tune --config {DEFAULT_TUNE_CONFIG} --output {folder.as_posix()}"


def train_command_for(folder: str | Path) -> str:
    """The command that writes the training run folder ``folder``."""
    f = _norm(folder)
    config = shipped_outputs("train").get(f)
    if config is not None:
        return f"washout-gym train --config {config}"
    return f"washout-gym train --config {DEFAULT_TRAIN_CONFIG} --output {f.as_posix()}"


def _looked_for(value: str | Path, shipped: bool = False, base: Path | None = None) -> str:
    p = Path(value)
    if p.is_absolute():
        text = f"looked for {p}"
    elif base is not None:
        text = f"looked for {base / p}, relative to the file that names it"
    else:
        text = f"looked for {Path.cwd() / p}, relative to the working directory"
    return text + (" and in the shipped configs" if shipped else "")


def require_reference(value: str | Path, where: str, base: Path | None = None) -> None:
    """A :class:`MissingPrerequisite` unless the washout parameter file ``value`` (an env
    block's ``overrides.reference``, named by ``where``, written in a file in folder ``base``;
    None: given on the command line) can be found under the path rule
    (:mod:`washout_gym.envs.config.paths`)."""
    from washout_gym.envs.config.paths import resolve_path

    try:
        resolve_path(value, base)
    except ConfigError as exc:
        p = _norm(value)
        made = tune_command_for(p if p.name == "washout.yaml" else p.parent / "washout.yaml")
        raise MissingPrerequisite(
            f"{where} refers to the washout parameter file {str(value)!r} (the tuned set "
            f"that a = 0 stands for), which does not exist "
            f"({_looked_for(value, shipped=True, base=base)}). It is written by a static "
            f"tuning run: "
            f"`{made}` (`washout-gym tune --export-washout BEST_JSON` makes it from an "
            f"existing tuner output). Run that first, or give "
            f"the tuned set kept elsewhere with `washout-gym train --reference "
            f"PATH/washout.yaml`") from exc


def tuned_washout_file(path: str | Path) -> Path:
    """The washout parameter file of ``--reference PATH``: a ``washout.yaml`` (or any washout
    parameter file) as given, or the ``washout.yaml`` beside a tuner's ``best.json`` / in its
    output folder; absolute, so that it means the same file wherever it is read."""
    p = Path(path)
    if p.is_dir() or p.name == "best.json":
        folder = p if p.is_dir() else p.parent
        p = folder / "washout.yaml"
        if not p.is_file():
            raise MissingPrerequisite(
                f"--reference {str(path)!r}: {str(p)!r} does not exist; a tuning run writes "
                f"it beside best.json (`washout-gym tune --export-washout "
                f"{(folder / 'best.json').as_posix()}` makes it from an existing best.json)")
    elif not p.is_file():
        raise MissingPrerequisite(f"--reference {str(path)!r} does not exist "
                                  f"({_looked_for(path)}); it is a tuned set's washout.yaml, "
                                  f"written by `{tune_command_for(p)}`")
    return p.resolve()


def require_agent_files(specs: Sequence[str]) -> None:
    """A :class:`MissingPrerequisite` for the first agent spec ``KIND:PATH`` whose file or
    run folder does not exist, naming the command that makes it."""
    from washout_gym.agents import parse_agent_spec

    for spec in specs:
        _, kind, path = parse_agent_spec(spec)
        if path is None or Path(path).exists():
            continue
        if kind in ("mpc", "mpc_preview") and path.startswith("pkg:"):
            continue                       # a shipped settings file: its reader names a miss
        if kind in ("tuned", "static"):
            made = tune_command_for(path)
            what = "a tuned set's best.json"
        elif kind in ("mpc", "mpc_preview"):
            raise MissingPrerequisite(
                f"agent {spec!r}: {path!r} does not exist ({_looked_for(path)}); it should be "
                f"an MPC settings YAML (docs/physics.md §9.7, e.g. configs/mpc/decay_3s.yaml "
                f"or pkg:mpc/decay_3s.yaml), "
                f"or leave the path out for the defaults")
        else:
            p = _norm(path)
            folder = p.parent if p.suffix == ".zip" else p
            made = train_command_for(folder)
            what = f"a {kind.upper()} run folder (or its best.zip / last.zip)"
        raise MissingPrerequisite(
            f"agent {spec!r}: {path!r} does not exist ({_looked_for(path)}); it should be "
            f"{what}, written by `{made}`")


def require_checkpoint(run_dir: str | Path, start: str) -> None:
    """A :class:`MissingPrerequisite` unless ``run_dir/last.zip`` exists (``--resume``);
    ``start`` is the command that starts the run."""
    last = Path(run_dir) / "last.zip"
    if not last.is_file():
        raise MissingPrerequisite(
            f"--resume: no checkpoint {str(last)!r} to resume from ({_looked_for(last)}); a "
            f"training run writes it: start one with `{start}` (without --resume)")
