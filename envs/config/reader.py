"""Reading YAML strictly: loading a config file and :class:`Reader`.

Every YAML file of washout-gym is read through :func:`load_yaml` (bounded and strict:
:mod:`washout_gym.envs.util.reading`) and then :class:`Reader`, which rejects unknown keys, missing
keys, wrong types and out-of-range values with a :class:`ConfigError` that names the file, the
key, the value (quoted short, :func:`~washout_gym.envs.util.text.quote`) and what is allowed. Paths
written in a file are resolved by the rule of :mod:`washout_gym.envs.config.paths` (relative to
that file; ``pkg:NAME`` for a shipped config). The loaders of the sibling modules turn the files
into frozen, typed config objects whose quantities are SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np

from washout_gym.envs.config.paths import (  # noqa: F401 - config_root re-exported
    canonical_path,
    config_root,
    resolve_path,
    source_base,
)
from washout_gym.envs.util.errors import ConfigError
from washout_gym.envs.util.reading import parse_yaml, read_text
from washout_gym.envs.util.text import escape_controls, quote


def resolve_config_path(path: str | Path, base: Path | None = None) -> Path:
    """The config file ``path`` names (see :mod:`washout_gym.envs.config.paths`)."""
    return resolve_path(path, base)


def load_yaml(path: str | Path, base: Path | None = None) -> tuple[dict[str, Any], str]:
    """Read a YAML mapping (``path`` resolved against ``base``, None: the working directory).
    Returns ``(data, source)``, source the canonical name of the file (``pkg:NAME`` for a
    shipped config, else its absolute path)."""
    p = resolve_config_path(path, base)
    src = canonical_path(p)
    data = parse_yaml(read_text(p, "config file", ConfigError, config=True), src, ConfigError)
    if not isinstance(data, dict):
        raise ConfigError(f"{src}: the top level must be a mapping of keys to values, "
                          f"got {type(data).__name__}")
    return data, src


# The Reader's accessors are named after the types they read, which shadows the builtins in
# the class body's annotations; these aliases keep the annotations meaning the builtins.
_Float: TypeAlias = float
_Int: TypeAlias = int
_Bool: TypeAlias = bool
_Str: TypeAlias = str


class Reader:
    """Strict reader of one mapping of a config file.

    Each accessor removes the key it reads; :meth:`finish` then rejects whatever is left
    (unknown keys). Error messages name ``source``, the dotted key, the value and what is
    allowed.
    """

    def __init__(self, data: Any, source: _Str, prefix: _Str = "",
                 base: Path | None = None) -> None:
        if not isinstance(data, Mapping):
            where = prefix.rstrip(".") or "<top level>"
            raise ConfigError(f"{source}: key '{where}': expected a mapping, "
                              f"got {type(data).__name__} {quote(data)}")
        self._data = dict(data)
        self._seen: set[str] = set()
        self.source = source
        self.prefix = prefix
        self.base = base if base is not None else source_base(source)

    def _key(self, key: _Str) -> _Str:
        return f"{self.prefix}{key}"

    def error(self, key: _Str, value: Any, allowed: _Str) -> ConfigError:
        """A :class:`ConfigError` naming the source, the dotted ``key``, the ``value`` and what is
        ``allowed``."""
        return ConfigError(f"{self.source}: key '{self._key(key)}': value {quote(value)} is not "
                           f"allowed; expected {allowed}")

    def has(self, key: _Str) -> _Bool:
        """True while ``key`` is present and not read yet."""
        return key in self._data

    def keys(self) -> list[_Str]:
        """The keys not read yet, in file order."""
        return list(self._data)

    def raw(self, key: _Str, default: Any = ...) -> Any:
        """The value of ``key`` unchecked, marked read; ``default`` if the key is absent (without
        a default, a missing key is an error)."""
        if key not in self._data:
            if default is ...:
                raise ConfigError(f"{self.source}: missing key '{self._key(key)}'")
            return default
        self._seen.add(key)
        return self._data.pop(key)

    def sub(self, key: _Str) -> Reader:
        """A reader of the mapping under ``key`` (its keys named ``key.<sub-key>`` in errors)."""
        return Reader(self.raw(key), self.source, f"{self._key(key)}.", self.base)

    def _missing(self, key: _Str, default: Any) -> _Bool:
        """True when ``key`` is absent and ``default`` is given: the accessor then returns the
        default as it is (a default is the code's value, not the file's, and is not
        validated: ``default=""`` for an optional description means "none")."""
        if key in self._data:
            return False
        if default is ...:
            raise ConfigError(f"{self.source}: missing key '{self._key(key)}'")
        return True

    def float(self, key: _Str, lo: _Float = -math.inf, hi: _Float = math.inf, *,
              lo_open: _Bool = False, hi_open: _Bool = False, default: Any = ...) -> _Float:
        """The number at ``key`` as a finite float in the range ``lo`` .. ``hi`` (closed unless
        ``lo_open`` / ``hi_open``); ``default`` if the key is absent."""
        if self._missing(key, default):
            return default  # type: ignore[no-any-return]
        v = self.raw(key)
        return self.check_float(key, v, lo, hi, lo_open=lo_open, hi_open=hi_open)

    def check_float(self, key: _Str, v: Any, lo: _Float = -math.inf, hi: _Float = math.inf, *,
                    lo_open: _Bool = False, hi_open: _Bool = False) -> _Float:
        """``v`` (read from ``key``) as a finite float in the range ``lo`` .. ``hi`` (closed
        unless ``lo_open`` / ``hi_open``), else an error naming ``key``; booleans are not
        numbers."""
        allowed = _range_text(lo, hi, lo_open, hi_open)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(key, v, f"a number {allowed}")
        x = float(v)
        if not math.isfinite(x):
            raise self.error(key, v, f"a finite number {allowed}")
        if x < lo or x > hi or (lo_open and x == lo) or (hi_open and x == hi):
            raise self.error(key, v, f"a number {allowed}")
        return x

    def int(self, key: _Str, lo: _Int = -(2**62), hi: _Int = 2**62, default: Any = ...) -> _Int:
        """The integer at ``key``, in [``lo``, ``hi``] (booleans are not integers); ``default``
        if the key is absent."""
        if self._missing(key, default):
            return default  # type: ignore[no-any-return]
        v = self.raw(key)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, v, f"an integer in [{lo}, {hi}]")
        if v < lo or v > hi:
            raise self.error(key, v, f"an integer in [{lo}, {hi}]")
        return int(v)

    def bool(self, key: _Str, default: Any = ...) -> _Bool:
        """The ``true`` / ``false`` at ``key``; ``default`` if the key is absent."""
        if self._missing(key, default):
            return default  # type: ignore[no-any-return]
        v = self.raw(key)
        if not isinstance(v, bool):
            raise self.error(key, v, "true or false")
        return v

    def str(self, key: _Str, default: Any = ...) -> _Str:
        """The non-empty string at ``key``, without control characters (tab and newlines
        allowed); ``default`` if the key is absent."""
        if self._missing(key, default):
            return default  # type: ignore[no-any-return]
        v = self.raw(key)
        if not isinstance(v, str) or not v:
            raise self.error(key, v, "a non-empty string")
        bad = sorted({c for c in v if escape_controls(c) != c and c not in "\t\n\r"})
        if bad:
            raise self.error(key, v, f"text without control characters (found "
                                     f"{[escape_controls(c) for c in bad]}, e.g. an ANSI "
                                     f"escape sequence)")
        return v

    def path(self, key: _Str, default: Any = ..., what: _Str = "config file") -> _Str:
        """A path to a file to read, resolved by the path rule against the folder of this
        file (:mod:`washout_gym.envs.config.paths`); returns its canonical name (``pkg:NAME``
        or an absolute path). A missing key gives ``default`` resolved the same way."""
        if self._missing(key, default):
            v = default
        else:
            v = self.str(key)
        p = resolve_path(v, self.base, what=what,
                         where=f"{self.source}: key '{self._key(key)}'")
        return canonical_path(p)

    def choice(self, key: _Str, choices: Sequence[_Str], default: Any = ...) -> _Str:
        """The value at ``key`` if it is one of ``choices``, as a string; ``default`` if the key
        is absent."""
        if self._missing(key, default):
            return default  # type: ignore[no-any-return]
        v = self.raw(key)
        if v not in choices:
            raise self.error(key, v, f"one of {list(choices)}")
        return str(v)

    def vector(self, key: _Str, n: _Int, lo: _Float = -math.inf, hi: _Float = math.inf, *,
               lo_open: _Bool = False, default: Any = ...) -> tuple[_Float, ...]:
        """The list of ``n`` numbers at ``key``, each as :meth:`check_float` checks it (``lo``,
        ``hi``, ``lo_open``); ``default`` (as a tuple) if the key is absent."""
        if self._missing(key, default):
            return tuple(default)
        v = self.raw(key)
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise self.error(key, v, f"a list of {n} numbers")
        return tuple(self.check_float(f"{key}[{i}]", x, lo, hi, lo_open=lo_open)
                     for i, x in enumerate(v))

    def matrix(self, key: _Str, rows: _Int, cols: _Int) -> np.ndarray:
        """The ``rows`` x ``cols`` nested list of finite numbers at ``key`` as an array."""
        v = self.raw(key)
        if not isinstance(v, (list, tuple)) or len(v) != rows:
            raise self.error(key, v, f"a list of {rows} rows of {cols} numbers")
        out = np.empty((rows, cols))
        for i, row in enumerate(v):
            if not isinstance(row, (list, tuple)) or len(row) != cols:
                raise self.error(f"{key}[{i}]", row, f"a list of {cols} numbers")
            for j, x in enumerate(row):
                out[i, j] = self.check_float(f"{key}[{i}][{j}]", x)
        return out

    def finish(self) -> None:
        """A :class:`ConfigError` listing the keys not read (unknown keys) and the allowed ones,
        if there are any left."""
        if self._data:
            unknown = sorted(self._data, key=str)
            allowed = sorted(self._seen)
            raise ConfigError(f"{self.source}: unknown key(s) "
                              f"{quote([self._key(str(k)) for k in unknown], 400)}; allowed "
                              f"here: {[self._key(k) for k in allowed]}")


def _range_text(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    if lo == -math.inf and hi == math.inf:
        return "(any finite value)"
    left = "(" if lo_open or lo == -math.inf else "["
    right = ")" if hi_open or hi == math.inf else "]"
    return f"in {left}{lo:g}, {hi:g}{right}"
