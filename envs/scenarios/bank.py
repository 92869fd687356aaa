"""The scenario bank of an environment: the scenarios its pool can draw, resampled to the sim
step and concatenated into one read-only ``(M, 6)`` array (specific force [m/s², aircraft body
axes, pilot station, gravity included], then body rate [rad/s]) that the env's compiled step
reads by row, so B members read their current samples without a loop over members.

Only the scenarios asked for are read (:meth:`ScenarioBank.ensure`): an env holds its pool,
plus any scenario a ``reset(options={"scenario": ...})`` names, never the rest of the library.
A bank larger than ``map_above`` rows (default :data:`MAP_ABOVE_ROWS`, about 2.8 hours at
0.01 s) is written once to the scenario cache (``<cache>/banks/``, atomically) and
memory-mapped: processes that draw from the same pool (parallel seeds, subprocess vector envs)
then share one copy in the page cache, and a construction after the first reads no scenario.
A mapped bank's key is the resampling step and, per scenario, its name and identity: for a
recording file its path, size and modification time (so the file is not read to find its
bank), for any other scenario the digest of its samples (:meth:`Scenario.digest`).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.scenarios import memo
from washout_gym.envs.util.io import atomic_write_bytes

Array = NDArray[np.float64]

MAP_ABOVE_ROWS = 1_000_000
"""Banks with more rows than this are memory-mapped from the cache (48 MB at 6 float64)."""

BANK_VERSION = "bank/1"
"""Version of the mapped-bank layout; part of every key."""


class ScenarioBank:
    """The resampled scenarios of one environment (module docstring).

    Args:
        config_path: the scenario library config (``scenarios.config`` of the env config).
        dt: the sim step [s] the scenarios are resampled to.
        map_above: memory-map the bank from the cache beyond this many rows (default
            :data:`MAP_ABOVE_ROWS`).
        cache_dir: the scenario cache root (default: the library's cache).

    Attributes:
        data: ``(M, 6)`` read-only float64 samples; rows ``offsets[i] .. offsets[i] +
            lengths[i]`` are scenario ``names[i]``. index: ``{name: i}``.
        mapped: the path of the memory-mapped file, or None (in memory).
    """

    def __init__(self, config_path: str, dt: float, map_above: int | None = None,
                 cache_dir: str | Path | None = None) -> None:
        self.config_path = config_path
        self.dt = dt
        self.map_above = int(MAP_ABOVE_ROWS if map_above is None else map_above)
        self.cache_dir = cache_dir
        self.names: list[str] = []
        self.index: dict[str, int] = {}
        self.offsets = np.zeros(0, dtype=np.int64)
        self.lengths = np.zeros(0, dtype=np.int64)
        self.data: Array = _frozen(np.zeros((0, 6)))
        self.mapped: Path | None = None

    def library(self) -> Any:  # ScenarioLibrary, imported lazily (it imports JSBSim helpers)
        """The scenario library of :attr:`config_path`."""
        from washout_gym.envs.scenarios.library import ScenarioLibrary

        return ScenarioLibrary.from_config(self.config_path, self.cache_dir)

    def ensure(self, names: Sequence[str]) -> None:
        """Make sure every scenario of ``names`` is in the bank (unknown names raise
        :class:`~washout_gym.envs.util.errors.ScenarioError` listing close matches)."""
        missing = [n for n in dict.fromkeys(names) if n not in self.index]
        if not missing:
            return
        lib = self.library()
        for n in missing:
            lib.entry(n)                       # an unknown name fails before anything is read
        self._build(lib, [*self.names, *missing])

    def _build(self, lib: Any, names: list[str]) -> None:
        parts: dict[str, Array] = {n: self.rows(n) for n in self.names}
        files = {n for n in names if _is_file(lib, n)}
        for n in names:
            if n not in parts and n not in files:
                parts[n] = _samples(lib, n, self.dt)
        key = self._key(lib, names, parts)
        path: Path | None = Path(lib.cache.root) / "banks" / f"{key[:32]}.npy"
        assert path is not None
        data = _load_mapped(path, names)
        if data is None:
            for n in names:           # recording files are read only when no bank has them
                if n not in parts:
                    parts[n] = _samples(lib, n, self.dt)
            rows = sum(len(parts[n]) for n in names)
            if rows > self.map_above:
                data = _write_mapped(path, names, parts)
            else:
                data, path = _frozen(np.concatenate([parts[n] for n in names])), None
        lengths = _lengths(path, names) if path is not None else \
            np.array([len(parts[n]) for n in names], dtype=np.int64)
        self._set(names, lengths, data, path)

    def _set(self, names: list[str], lengths: NDArray[np.int64], data: Array,
             path: Path | None) -> None:
        self.names = list(names)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.lengths = lengths
        self.offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
        self.data = data
        self.mapped = path

    @property
    def f(self) -> Array:
        """``(M, 3)`` specific force of every sample [m/s^2] (a read-only view of ``data``)."""
        return self.data[:, :3]

    @property
    def w(self) -> Array:
        """``(M, 3)`` angular rate of every sample [rad/s] (a read-only view of ``data``)."""
        return self.data[:, 3:]

    def rows(self, name: str) -> Array:
        """The ``(n, 6)`` samples of scenario ``name`` (a read-only view)."""
        i = self.index[name]
        return self.data[self.offsets[i]:self.offsets[i] + self.lengths[i]]

    # -- memory-mapped banks ----------------------------------------------------------------

    def _key(self, lib: Any, names: list[str], parts: dict[str, Array]) -> str:
        ident: list[list[Any]] = []
        for n in names:
            if n in parts:
                ident.append([n, "digest", hashlib.sha256(parts[n].tobytes()).hexdigest()])
            else:
                p = Path(lib.entry(n).path)
                st = p.stat()
                ident.append([n, "file", str(p.resolve()), st.st_size, st.st_mtime_ns])
        text = json.dumps({"version": BANK_VERSION, "dt": self.dt, "scenarios": ident},
                          sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        if self.mapped is not None:  # a mapped bank pickles as its file, not its samples
            state["data"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if self.data is None:
            assert self.mapped is not None
            data = _load_mapped(self.mapped, self.names)
            if data is None:  # the cache was cleared: rebuild
                names, self.names, self.index = self.names, [], {}
                self.data = _frozen(np.zeros((0, 6)))
                self.ensure(names)
                return
            self.data = data
        else:
            self.data = _frozen(np.asarray(self.data))


def _frozen(a: Array) -> Array:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def _is_file(lib: Any, name: str) -> bool:
    e = lib.entry(name)
    return e.generator == "file" and e.path is not None


def _samples(lib: Any, name: str, dt: float) -> Array:
    """``(n, 6)`` read-only samples of one scenario resampled to ``dt``: f [m/s²] then omega
    [rad/s]; a synthetic scenario's or a JSBSim flight's from the process-wide memo
    (:mod:`.memo`) when it holds them under the same reading limits."""
    key = lib.memo_key(name)
    if key is not None:
        got = memo.SAMPLES.get(memo.samples_key(key, dt))
        if got is not None:
            return got
    sc = lib.get(name).resample(dt)
    out = _frozen(np.concatenate([np.asarray(sc.specific_force, dtype=np.float64),
                                  np.asarray(sc.angular_rate, dtype=np.float64)], axis=1))
    key = lib.memo_key(name)        # again: loading a flight may have written its entry
    if key is not None:
        memo.SAMPLES.put(memo.samples_key(key, dt), out, out.nbytes)
    return out


def _write_mapped(path: Path, names: list[str], parts: dict[str, Array]) -> Array:
    """Write the bank to ``path`` (npy, through a temp file and a rename, then its index
    ``path.json``) and return it memory-mapped."""
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = sum(len(parts[n]) for n in names)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        mm = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.float64, shape=(rows, 6))
        at = 0
        for n in names:
            mm[at:at + len(parts[n])] = parts[n]
            at += len(parts[n])
        mm.flush()
        del mm
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    meta = {"names": names, "lengths": [len(parts[n]) for n in names], "rows": rows}
    atomic_write_bytes(path.with_suffix(".json"), json.dumps(meta).encode())
    data = _load_mapped(path, names)
    assert data is not None
    return data


def _lengths(path: Path, names: list[str]) -> NDArray[np.int64]:
    info = json.loads(path.with_suffix(".json").read_text(encoding="utf-8"))
    return np.array(info["lengths"], dtype=np.int64)


def _load_mapped(path: Path, names: list[str]) -> Array | None:
    """The mapped bank at ``path`` if it and its index ``path.json`` exist and agree."""
    try:
        info = json.loads(path.with_suffix(".json").read_text(encoding="utf-8"))
        data = np.load(path, mmap_mode="r", allow_pickle=False)
    except (OSError, ValueError):
        return None
    if info.get("names") != list(names) or data.shape != (info.get("rows"), 6) \
            or sum(info.get("lengths", [])) != data.shape[0] or data.dtype != np.float64 \
            or not data.flags.c_contiguous:
        return None
    return data
