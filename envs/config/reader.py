"""Reading YAML strictly: the shipped configs folder, path resolution, and :class:`Reader`.

Every YAML file in ``configs/`` is read through :class:`Reader`, which rejects unknown keys,
missing keys, wrong types and out-of-range values with a :class:`ConfigError` that names the
file, the key, the value and what is allowed. The loaders of the sibling modules turn the files
into frozen, typed config objects whose quantities are SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
import yaml

from washout_gym.envs.errors import ConfigError


def config_root() -> Path:
    """The folder of the shipped configs (package data ``washout_gym.configs``)."""
    return Path(str(resources.files("washout_gym.configs")))


def resolve_config_path(path: str | Path) -> Path:
    """A user path as given, else a path relative to the shipped ``configs/`` folder."""
    p = Path(path)
    if p.is_file():
        return p
    shipped = config_root() / p
    if shipped.is_file():
        return shipped
    raise ConfigError(f"config file {str(path)!r} not found (neither as given nor under "
                      f"the shipped configs folder {config_root()})")


def load_yaml(path: str | Path) -> tuple[dict[str, Any], str]:
    """Read a YAML mapping. Returns ``(data, source_name)``."""
    p = resolve_config_path(path)
    try:
        text = p.read_text(encoding="utf-8")
        data = yaml.safe_load(text)
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot read config file: {exc}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: the top level must be a mapping of keys to values, "
                          f"got {type(data).__name__}")
    return data, str(p)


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

    def __init__(self, data: Any, source: _Str, prefix: _Str = "") -> None:
        if not isinstance(data, Mapping):
            where = prefix.rstrip(".") or "<top level>"
            raise ConfigError(f"{source}: key '{where}': expected a mapping, "
                              f"got {type(data).__name__} {data!r}")
        self._data = dict(data)
        self._seen: set[str] = set()
        self.source = source
        self.prefix = prefix

    def _key(self, key: _Str) -> _Str:
        return f"{self.prefix}{key}"

    def error(self, key: _Str, value: Any, allowed: _Str) -> ConfigError:
        return ConfigError(f"{self.source}: key '{self._key(key)}': value {value!r} is not "
                           f"allowed; expected {allowed}")

    def has(self, key: _Str) -> _Bool:
        return key in self._data

    def raw(self, key: _Str, default: Any = ...) -> Any:
        if key not in self._data:
            if default is ...:
                raise ConfigError(f"{self.source}: missing key '{self._key(key)}'")
            return default
        self._seen.add(key)
        return self._data.pop(key)

    def sub(self, key: _Str) -> Reader:
        return Reader(self.raw(key), self.source, f"{self._key(key)}.")

    def float(self, key: _Str, lo: _Float = -math.inf, hi: _Float = math.inf, *,
              lo_open: _Bool = False, hi_open: _Bool = False, default: Any = ...) -> _Float:
        v = self.raw(key, default)
        return self.check_float(key, v, lo, hi, lo_open=lo_open, hi_open=hi_open)

    def check_float(self, key: _Str, v: Any, lo: _Float = -math.inf, hi: _Float = math.inf, *,
                    lo_open: _Bool = False, hi_open: _Bool = False) -> _Float:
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
        v = self.raw(key, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, v, f"an integer in [{lo}, {hi}]")
        if v < lo or v > hi:
            raise self.error(key, v, f"an integer in [{lo}, {hi}]")
        return int(v)

    def bool(self, key: _Str, default: Any = ...) -> _Bool:
        v = self.raw(key, default)
        if not isinstance(v, bool):
            raise self.error(key, v, "true or false")
        return v

    def str(self, key: _Str, default: Any = ...) -> _Str:
        v = self.raw(key, default)
        if not isinstance(v, str) or not v:
            raise self.error(key, v, "a non-empty string")
        return v

    def choice(self, key: _Str, choices: Sequence[_Str], default: Any = ...) -> _Str:
        v = self.raw(key, default)
        if v not in choices:
            raise self.error(key, v, f"one of {list(choices)}")
        return str(v)

    def vector(self, key: _Str, n: _Int, lo: _Float = -math.inf, hi: _Float = math.inf, *,
               lo_open: _Bool = False, default: Any = ...) -> tuple[_Float, ...]:
        v = self.raw(key, default)
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise self.error(key, v, f"a list of {n} numbers")
        return tuple(self.check_float(f"{key}[{i}]", x, lo, hi, lo_open=lo_open)
                     for i, x in enumerate(v))

    def matrix(self, key: _Str, rows: _Int, cols: _Int) -> np.ndarray:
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
        if self._data:
            unknown = sorted(self._data)
            allowed = sorted(self._seen)
            raise ConfigError(f"{self.source}: unknown key(s) "
                              f"{[self._key(k) for k in unknown]}; allowed here: "
                              f"{[self._key(k) for k in allowed]}")


def _range_text(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    if lo == -math.inf and hi == math.inf:
        return "(any finite value)"
    left = "(" if lo_open or lo == -math.inf else "["
    right = ")" if hi_open or hi == math.inf else "]"
    return f"in {left}{lo:g}, {hi:g}{right}"
