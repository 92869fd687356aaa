"""On-disk cache of flown (JSBSim) scenarios.

Location: ``cache_dir`` if given, else ``$WASHOUT_GYM_CACHE``, else
``platformdirs.user_cache_dir("washout-gym")``; entries live under ``<root>/scenarios/``.
The key hashes everything that determines a trace: aircraft profile, manoeuvre, drawn
parameters, seed, the jsbsim package version and :data:`GENERATOR_VERSION` (bump it whenever
the flight scripts change). Entries are scenario NPZ files written atomically
(:mod:`washout_gym.envs.util.io`) with a digest that is verified on load, and like every scenario
they pass the plausibility checks; a damaged entry is regenerated with a warning, never
returned.

Concurrent use: making an entry holds an exclusive lock on ``<entry>.lock`` (``flock``), and
the entry is looked up again once the lock is held, so two processes building the same library
(two ``washout-gym scenarios build``) never fly the same scenario twice: the second waits for
the first and loads its result. A lock dies with its process, so a killed build blocks nobody.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from washout_gym.envs.scenarios.record import Scenario
from washout_gym.envs.util.errors import ScenarioError
from washout_gym.envs.util.io import exclusive_lock

GENERATOR_VERSION = "jsbsim-flight/3"
"""Version of the flight scripts; part of every cache key (3: the attitude held in the principal
range, psi no longer unwrapped, so older entries are not read back)."""

ENV_VAR = "WASHOUT_GYM_CACHE"


class CacheWarning(UserWarning):
    """A cache entry was damaged and has been regenerated."""


def default_cache_dir() -> Path:
    """``$WASHOUT_GYM_CACHE`` if set, else the user cache folder of washout-gym."""
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env).expanduser()
    import platformdirs

    return Path(platformdirs.user_cache_dir("washout-gym"))


def cache_key(parts: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``parts`` plus :data:`GENERATOR_VERSION`."""
    text = json.dumps({**parts, "generator": GENERATOR_VERSION}, sort_keys=True,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class ScenarioCache:
    """Get-or-make of scenarios by key, stored as NPZ under ``root/scenarios``."""

    def __init__(self, root: str | Path | None = None) -> None:
        self.root = Path(root).expanduser() if root is not None else default_cache_dir()
        self.folder = self.root / "scenarios"
        self.hits = 0
        self.misses = 0

    def path(self, name: str, key: str) -> Path:
        """The NPZ file of scenario ``name`` under cache ``key`` (the name made file-safe, the key
        shortened to 20 characters)."""
        safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
        return self.folder / f"{safe}-{key[:20]}.npz"

    def get_or_make(self, name: str, parts: Mapping[str, Any],
                    make: Callable[[], Scenario]) -> Scenario:
        """The cached scenario for ``parts`` or, on a miss or a damaged entry, ``make()``
        (then stored). Making holds the entry's lock (see the module docstring)."""
        key = cache_key(parts)
        p = self.path(name, key)
        sc = self._load(p, name, key)
        if sc is not None:
            return sc
        with contextlib.ExitStack() as stack:
            try:
                stack.enter_context(exclusive_lock(p.with_suffix(".lock")))
                sc = self._load(p, name, key)  # made by another process while we waited
                if sc is not None:
                    return sc
            except OSError:  # a read-only cache folder: make without the lock
                pass
            self.misses += 1
            sc = make()
            sc = sc.replace(params={**sc.params, "cache_key": key})
            try:
                sc.to_npz(p)
            except OSError as exc:
                warnings.warn(f"scenario cache: cannot write {p} ({exc}); continuing uncached",
                              CacheWarning, stacklevel=2)
            return sc

    def _load(self, p: Path, name: str, key: str) -> Scenario | None:
        if not p.exists():
            return None
        try:
            sc = Scenario.from_npz(p)
            if sc.params.get("cache_key") != key or sc.name != name:
                raise ScenarioError(f"{p}: entry does not match its key")
        except ScenarioError as exc:
            warnings.warn(f"scenario cache: damaged entry regenerated ({exc})",
                          CacheWarning, stacklevel=3)
            return None
        self.hits += 1
        return sc
