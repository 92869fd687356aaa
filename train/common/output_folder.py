"""Which command's output a folder holds, and when a new run may write into it: nothing the
user wrote is lost.

Four commands fill an output folder: ``washout-gym train`` (a training run), ``washout-gym
tune`` (a static tuning or a bank; its static Pareto front, ``--front``, in
``<output>/front/``), ``washout-gym tune --policy`` (a policy search) and ``washout-gym
fit-forecast`` (a forecast fit). Each is known
by the files only it writes (:data:`OUTPUT_KINDS`) and, for the commands that write one, by
the first line of its resolved ``config.yaml``. A new run into a folder:

- that holds another command's output, or a ``config.yaml`` that this command did not write
  (the user's own, say), is refused always (:func:`check_output_folder`);
- that holds an earlier output of the same command is refused unless it is replaced
  (``--overwrite``; ``washout-gym experiment`` re-runs its own steps so) or continued (a
  policy search's ``--resume``, a training run's, which :mod:`~washout_gym.train.learning.training`
  checks itself);
- is checked after its config has been validated and its env built, before anything is
  written, so a run that fails leaves the folder as it was.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from washout_gym.envs.util.errors import InputError
from washout_gym.envs.util.text import show


@dataclass(frozen=True)
class OutputKind:
    """One command's output: the command, what its output is called, the files (or folders)
    only it writes, and the first line of its ``config.yaml`` ("" : it writes none)."""

    command: str
    what: str
    files: tuple[str, ...]
    header: str = ""


OUTPUT_KINDS: dict[str, OutputKind] = {
    "train": OutputKind("washout-gym train", "a training run",
                        ("best.zip", "last.zip", "state.json", "eval.csv",
                         "best_vecnormalize.pkl", "last_vecnormalize.pkl", "replay_buffer.pkl"),
                        "# resolved training config"),
    "tune": OutputKind("washout-gym tune", "a static tuning",
                       ("best.json", "bank.json", "washout.yaml", "convergence.png"),
                       "# resolved tune config"),
    "front": OutputKind("washout-gym tune --front", "a static Pareto front",
                        ("front.json", "front.csv")),
    "policy": OutputKind("washout-gym tune --policy", "a policy search",
                         ("policy.json", "checkpoint.json"),
                         "# resolved policy-search config"),
    "forecast": OutputKind("washout-gym fit-forecast", "a forecast fit",
                           ("forecaster.json", "mpc.yaml", "adaptive.yaml", "fit.csv")),
}
"""The commands that fill an output folder, by key."""


def _config_owner(folder: Path) -> str | None:
    """The key of the command whose header the folder's ``config.yaml`` starts with; "" for a
    ``config.yaml`` no command wrote; None when there is none."""
    path = folder / "config.yaml"
    if not path.is_file():
        return None
    try:
        with path.open("r", encoding="utf-8", errors="replace") as fh:
            first = fh.readline()
    except OSError:
        return ""
    return next((k for k, kind in OUTPUT_KINDS.items()
                 if kind.header and first.startswith(kind.header)), "")


def check_output_folder(folder: str | Path, kind: str, overwrite: bool = False,
                        resume: bool = False, config: str | Path | None = None,
                        flag: str = "--overwrite") -> list[str]:
    """Refuse (:class:`InputError`, nothing changed) a new ``kind`` run into ``folder`` when
    it holds another command's output or a ``config.yaml`` this command did not write (unless
    that file is ``config``, the run's own config), or an earlier ``kind`` output unless
    ``overwrite`` or ``resume`` (module docstring). ``config``: the run's config source as
    its config object holds it (a path, or ``<mapping>`` / ``pkg:...``, which is never the
    folder's file). Returns the earlier output's files found (the caller replaces them)."""
    mine = OUTPUT_KINDS[kind]
    p = Path(folder)
    if not p.is_dir():
        return []
    own_config = config is not None and (p / "config.yaml").is_file() and \
        Path(config).is_file() and (p / "config.yaml").samefile(config)
    for key, other in OUTPUT_KINDS.items():
        found = [f for f in other.files if (p / f).exists()]
        if key != kind and found:
            raise InputError(
                f"output folder {show(p)} holds {other.what} ({', '.join(found)}, written by "
                f"`{other.command}`); {mine.command} does not write into another command's "
                f"output, with or without {flag}: nothing was changed. Choose another --output")
    owner = _config_owner(p)
    if mine.header and owner is not None and owner != kind and not own_config:
        by = f"written by `{OUTPUT_KINDS[owner].command}`" if owner else \
            "not written by washout-gym"
        raise InputError(
            f"output folder {show(p)} holds a config.yaml {by}, which {mine.command} would "
            f"replace with its own: nothing was changed. Choose another --output")
    earlier = [f for f in mine.files if (p / f).exists()]
    if owner == kind and mine.header:
        earlier.append("config.yaml")
    if earlier and not (overwrite or resume):
        raise InputError(
            f"output folder {show(p)} already holds {mine.what} ({', '.join(earlier)}); "
            f"nothing was changed. Write into another --output, or replace it with {flag}")
    return earlier


def remove_earlier(folder: str | Path, files: list[str], keep: tuple[str, ...] = ()) -> None:
    """Remove the earlier output's ``files`` (:func:`check_output_folder`'s list) that the new
    run does not write itself (``keep``: it replaces them), so the folder holds one run's
    files; called only once the new run has been validated."""
    for name in files:
        if name not in keep:
            (Path(folder) / name).unlink(missing_ok=True)


__all__ = ["OUTPUT_KINDS", "OutputKind", "check_output_folder", "remove_earlier"]
