"""Where an agent's environment came from, written so that it can be checked.

An agent file (a run's ``env.json``, a tuner's ``best.json``) records the env spec the agent was
trained or tuned on: ``{"config": ..., "overrides": {...}}``. Its paths are written by the path
rule's writer form (:func:`~washout_gym.envs.config.paths.portable_path`: ``pkg:NAME`` for a
shipped config, else relative to the agent file's folder), and ``files`` records, for every
file that gives the agent's actions and observations their meaning (the env config, its
washout reference set, the SPMS / FSAA / perception data, any file named in the overrides),
that path and the file's SHA-256::

    "files": {"config": {"path": "pkg:env/spms.yaml", "sha256": "..."},
              "reference": {"path": "../tuned/washout.yaml", "sha256": "..."}, ...}

Reading it back (:func:`verified_env_spec`) resolves the paths against the agent file's folder
(never the working directory) and checks every hash: a moved, missing or substituted file is a
:class:`CheckpointError` naming it, never silently used. Every role the env reads must be
recorded: a ``files`` that is empty or lacks a role (an edited file) is refused, and so are
the bank and shadow set an env config names (hashed like the config itself).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from washout_gym.envs.config.env import EnvConfig, canonical_paths, load_env_config, map_paths
from washout_gym.envs.config.paths import (
    PKG,
    canonical_path,
    file_sha256,
    portable_path,
    resolve_path,
)
from washout_gym.envs.util.errors import CheckpointError, ConfigError
from washout_gym.envs.util.text import quote


def env_files(config: Path, cfg: EnvConfig, overrides: Mapping[str, Any]) -> dict[str, Path]:
    """The files that give an env config's actions and observations their meaning, by role
    (``config`` (the file ``cfg`` was read from), ``reference``, ``sim.spms``, ``sim.fsaa``,
    ``sim.perception``, the action bank ``action_bank.file`` and the shadow set
    ``reward.shadow_params`` when the env has them, whether the config file or the overrides
    name them, and any path in ``overrides``), resolved."""
    out: dict[str, Path] = {"config": config}
    out["reference"] = resolve_path(cfg.reference.source)
    out["sim.spms"] = resolve_path(cfg.sim.spms.source)
    out["sim.fsaa"] = resolve_path(cfg.sim.fsaa.source)
    out["sim.perception"] = resolve_path(cfg.sim.perception.source)
    if cfg.bank is not None:
        out["action_bank.file"] = resolve_path(cfg.bank.source)
    if cfg.reward.shadow is not None:
        out["reward.shadow_params"] = resolve_path(cfg.reward.shadow.source)

    def note(key: str, value: str) -> str:
        out[key] = resolve_path(value)
        return value

    map_paths(overrides, note)
    return out


def portable_env_spec(spec: Mapping[str, Any], folder: Path) -> dict[str, Any]:
    """``spec`` (``{"config", "overrides"}``, paths as code or the command line gave them)
    written for a file in ``folder``: portable paths plus ``files`` with hashes."""
    config = resolve_path(str(spec.get("config") or "pkg:env/spms.yaml"))
    overrides = canonical_paths(dict(spec.get("overrides") or {}), None, "env overrides")
    cfg = load_env_config(config, **overrides)

    def portable(_key: str, value: str) -> str:
        return portable_path(resolve_path(value), folder)

    files = {role: {"path": portable_path(p, folder), "sha256": file_sha256(p)}
             for role, p in env_files(config, cfg, overrides).items()}
    return {"config": portable_path(config, folder),
            "overrides": map_paths(overrides, portable), "files": files}


def verified_env_spec(spec: Any, folder: Path, where: str, trust: bool = False
                      ) -> dict[str, Any] | None:
    """The env spec of an agent file in ``folder`` with its paths resolved (canonical), after
    checking every recorded file's hash; ``where`` names the agent file in errors. A spec
    without ``files`` (an older washout-gym) is accepted only if it names shipped configs,
    or with ``trust``."""
    if spec is None:
        return None
    if not isinstance(spec, dict) or not isinstance(spec.get("overrides", {}), dict):
        raise CheckpointError(f"{where}: 'env' must be a mapping {{config, overrides}}, got "
                              f"{quote(spec)}")
    config = spec.get("config") or "pkg:env/spms.yaml"
    overrides = spec.get("overrides") or {}
    files = spec.get("files")
    if files is None and not trust:
        named = [str(config), *_paths_in(overrides)]
        if any(not n.startswith(PKG) and not _is_shipped_name(n, folder) for n in named):
            raise CheckpointError(
                f"{where}: the env spec names file(s) {named} without content hashes (written "
                f"by an older washout-gym), so a moved or substituted file cannot be detected; "
                f"refused. Re-save the agent, or pass --trust-checkpoint / trust=True")
    try:
        resolved_config = resolve_path(config, folder, what="env config",
                                       error=CheckpointError, where=f"{where}: 'env.config'")
        canon = canonical_paths(overrides, folder, f"{where}: 'env.overrides'")
    except ConfigError as exc:
        raise CheckpointError(f"{exc} (moved since the agent was saved?)") from None
    out = {"config": canonical_path(resolved_config), "overrides": canon}
    if files is None:
        return out
    if not isinstance(files, dict):
        raise CheckpointError(f"{where}: 'env.files' must be a mapping, got {quote(files)}")
    for role, rec in files.items():
        if not isinstance(rec, dict) or not isinstance(rec.get("path"), str) or \
                not isinstance(rec.get("sha256"), str):
            raise CheckpointError(f"{where}: 'env.files.{role}' must be {{path, sha256}}, got "
                                  f"{quote(rec)}")
        try:
            p = resolve_path(rec["path"], folder, what=f"file {role!r}", error=CheckpointError,
                             where=where)
        except CheckpointError as exc:
            raise CheckpointError(f"{exc}; it was recorded (relative to {folder}) when the "
                                  f"agent was saved: moved or deleted since?") from None
        digest = file_sha256(p)
        if digest != rec["sha256"]:
            raise CheckpointError(
                f"{where}: file {role!r} {p} is not the one the agent was saved with (SHA-256 "
                f"{digest[:12]}..., recorded {rec['sha256'][:12]}...): it was changed or "
                f"substituted; refused rather than run the agent around other data")
    cfg = load_env_config(resolved_config, **canon)
    needed = env_files(resolved_config, cfg, canon)
    missing = [role for role in needed if role not in files]
    if missing and not trust:
        raise CheckpointError(
            f"{where}: 'env.files' records no hash for {missing} (it has {sorted(files)}), so "
            f"those files could have been substituted unseen; refused. Every file the env "
            f"reads must be recorded: re-save the agent, or pass --trust-checkpoint / "
            f"trust=True")
    now = {role: str(p.resolve()) for role, p in needed.items()}
    for role, rec in files.items():
        want = str(resolve_path(rec["path"], folder).resolve())
        if now.get(role) != want:
            raise CheckpointError(f"{where}: the env spec resolves {role!r} to "
                                  f"{now.get(role)}, but the recorded file is {want}")
    return out


def _paths_in(overrides: Mapping[str, Any]) -> list[str]:
    found: list[str] = []

    def note(_key: str, value: str) -> str:
        found.append(value)
        return value

    map_paths(overrides, note)
    return found


def _is_shipped_name(name: str, folder: Path) -> bool:
    """A bare name that resolves to a shipped config (no file of that name beside the agent)."""
    try:
        return resolve_path(name, folder).resolve() != (folder / name).resolve()
    except ConfigError:
        return False
