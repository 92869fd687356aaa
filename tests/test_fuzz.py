"""Property-based fuzzing of what users write: config files and recordings.

The property, for every loader: on any input it either returns or raises its own error type
(:class:`ConfigError` for configs, :class:`ScenarioError` for recordings), never a bare
``KeyError`` / ``TypeError`` / ``ValueError`` / ``yaml`` / ``zipfile`` traceback from deep
inside. Inputs are the shipped files with random mutations (a value replaced by arbitrary
YAML data at a random path, a key deleted, an unknown key added) and arbitrary text or bytes.
"""

from __future__ import annotations

import copy
import io
import math
import os
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from washout_gym.envs.config import (
    config_root,
    load_fsaa,
    load_perception,
    load_spms,
    load_washout,
)
from washout_gym.envs.config.env import load_env_config
from washout_gym.envs.scenarios.recordings import read_recording
from washout_gym.envs.util.errors import ConfigError, ScenarioError

FUZZ = settings(max_examples=int(os.environ.get("WASHOUT_FUZZ_EXAMPLES", "60")), deadline=None,
                derandomize=True, suppress_health_check=[HealthCheck.too_slow])
"""60 fixed examples per property in the default run; ``WASHOUT_FUZZ_EXAMPLES=2000`` for a
deeper search."""

# arbitrary YAML-able data
scalars = (st.none() | st.booleans() | st.integers(-10**6, 10**6)
           | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12))
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=6)
                      | st.dictionaries(st.text(max_size=8), inner, max_size=4),
                      max_leaves=12)


def _paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path to a value inside nested dicts/lists."""
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for k, v in data.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _paths(v, (*prefix, i))
    return out


@st.composite
def mutated(draw: st.DrawFn, base: dict[str, Any]) -> dict[str, Any]:
    """``base`` with 1-3 random mutations."""
    data = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent: Any = data
        for k in path[:-1]:
            parent = parent[k]
        op = draw(st.sampled_from(["replace", "delete", "add", "scale"]))
        key = path[-1]
        if op == "replace":
            parent[key] = draw(values)
        elif op == "delete":
            del parent[key]
        elif op == "add" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=10))] = draw(values)
        elif op == "scale" and isinstance(parent[key], (int, float)) and \
                not isinstance(parent[key], bool):
            parent[key] = parent[key] * draw(st.sampled_from([-1, 0, 1e-9, 1e9, math.nan]))
    return data


def _shipped(name: str) -> dict[str, Any]:
    return yaml.safe_load((config_root() / name).read_text(encoding="utf-8"))


def _as_file(text: str | bytes, suffix: str = ".yaml") -> Path:
    d = Path(tempfile.mkdtemp(prefix="washout-fuzz-"))
    p = d / f"fuzz{suffix}"
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return p


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, allow_unicode=True)


def _accepts_or_own_error(load: Callable[[Path], Any], path: Path,
                          error: type[Exception]) -> None:
    try:
        load(path)
    except error as exc:
        assert str(exc), "an error must say what is wrong"
    finally:
        path.unlink(missing_ok=True)
        path.parent.rmdir()


# ---------------------------------------------------------------------------------------------
# Config files
# ---------------------------------------------------------------------------------------------

LOADERS: dict[str, Callable[[Path], Any]] = {
    "env/spms.yaml": load_env_config,
    "spms.yaml": load_spms,
    "fsaa.yaml": load_fsaa,
    "perception.yaml": load_perception,
    "washout/reference_spms.yaml": load_washout,
}


@pytest.mark.parametrize("name", list(LOADERS))
@FUZZ
@given(data=st.data())
def test_mutated_config_files(name: str, data: st.DataObject) -> None:
    doc = data.draw(mutated(_shipped(name)))
    _accepts_or_own_error(LOADERS[name], _as_file(_dump(doc)), ConfigError)


@FUZZ
@given(text=st.text(max_size=200))
def test_arbitrary_text_as_env_config(text: str) -> None:
    _accepts_or_own_error(load_env_config, _as_file(text), ConfigError)


@FUZZ
@given(blob=st.binary(max_size=200))
def test_arbitrary_bytes_as_spms_config(blob: bytes) -> None:
    _accepts_or_own_error(load_spms, _as_file(blob), ConfigError)


@FUZZ
@given(override=st.dictionaries(st.sampled_from(["sim", "reward", "scenarios", "action",
                                                 "decision_interval", "static",
                                                 "terminate_on", "max_episode_steps"]),
                                values, max_size=2))
def test_arbitrary_env_overrides(override: dict[str, Any]) -> None:
    try:
        load_env_config("env/spms.yaml", **override)
    except ConfigError as exc:
        assert str(exc)


@FUZZ
@given(data=st.data())
def test_mutated_train_config(data: st.DataObject) -> None:
    from washout_gym.train.learning.training import read_train_config

    doc = data.draw(mutated(_shipped("train/ppo.yaml")))
    _accepts_or_own_error(read_train_config, _as_file(_dump(doc)), ConfigError)


# ---------------------------------------------------------------------------------------------
# Recordings
# ---------------------------------------------------------------------------------------------

COLUMNS = ["t_s", "fx_m_s2", "fy_m_s2", "fz_m_s2", "p_rad_s", "q_rad_s", "r_rad_s"]
ALT_UNITS = ["t_ms", "fx_g", "fz_ft_s2", "p_deg_s", "pdot_rad_s2", "phi_deg", "theta_rad",
             "psi_rad", "bogus_x", "t", ""]
cells = (st.floats(allow_nan=True, allow_infinity=True).map(repr)
         | st.integers(-10**9, 10**9).map(str)
         | st.text(alphabet=st.characters(blacklist_characters=",\n\r"), max_size=6))


def _good_table(n: int = 230) -> np.ndarray:
    t = np.arange(n) * 0.1
    tab = np.zeros((n, 7))
    tab[:, 0] = t
    tab[:, 1] = 0.3 * np.sin(t)
    tab[:, 3] = -9.80665
    tab[:, 4] = 0.02 * np.cos(t)
    return tab


@st.composite
def csv_recordings(draw: st.DrawFn) -> str:
    """A good recording with random damage: header changes, cell changes, lost lines, cut."""
    header = list(COLUMNS)
    for _ in range(draw(st.integers(0, 2))):
        i = draw(st.integers(0, len(header) - 1))
        header[i] = draw(st.sampled_from(ALT_UNITS))
    rows = [[repr(float(x)) for x in r] for r in _good_table()]
    for _ in range(draw(st.integers(0, 4))):
        r, c = draw(st.integers(0, len(rows) - 1)), draw(st.integers(0, 6))
        rows[r][c] = draw(cells)
    if draw(st.booleans()):
        del rows[draw(st.integers(0, len(rows) - 1)):][:draw(st.integers(0, 300))]
    comments = draw(st.sampled_from(["", "# name: x\n", "# params: {not json\n",
                                     "# params: [1, 2]\n", "# family: \n"]))
    text = comments + ",".join(header) + "\n" + "".join(",".join(r) + "\n" for r in rows)
    if draw(st.booleans()):
        text = text[: draw(st.integers(0, len(text)))]
    return text


@FUZZ
@given(text=csv_recordings())
def test_damaged_csv_recordings(text: str) -> None:
    _accepts_or_own_error(read_recording, _as_file(text, ".csv"), ScenarioError)


@FUZZ
@given(text=st.text(max_size=300))
def test_arbitrary_text_as_csv_recording(text: str) -> None:
    _accepts_or_own_error(read_recording, _as_file(text, ".csv"), ScenarioError)


npz_arrays = st.sampled_from(["float", "int", "bool", "str", "2d", "empty", "nan", "short",
                              "object"])


def _array(kind: str, good: np.ndarray) -> np.ndarray:
    return {
        "float": good, "int": good.astype(np.int64), "bool": good > 0,
        "str": good.astype(str), "2d": np.stack([good, good], axis=1),
        "empty": np.zeros(0), "nan": np.where(np.arange(good.size) == 7, np.nan, good),
        "short": good[:5], "object": np.array([None] * good.size, dtype=object),
    }[kind]


@FUZZ
@given(kinds=st.lists(npz_arrays, min_size=7, max_size=7),
       drop=st.sets(st.integers(0, 6), max_size=2),
       extra=st.sampled_from(["", "bogus_m", "pdot_rad_s2"]),
       cut=st.none() | st.integers(0, 4000))
def test_damaged_npz_recordings(kinds: list[str], drop: set[int], extra: str,
                                cut: int | None) -> None:
    tab = _good_table()
    arrays = {c: _array(k, tab[:, i]) for i, (c, k) in enumerate(zip(COLUMNS, kinds))
              if i not in drop}
    if extra:
        arrays[extra] = tab[:, 1]
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    blob = buf.getvalue()
    if cut is not None:
        blob = blob[:cut]
    _accepts_or_own_error(read_recording, _as_file(blob, ".npz"), ScenarioError)


@FUZZ
@given(names=st.lists(st.text(min_size=1, max_size=8), max_size=3, unique=True),
       blob=st.binary(max_size=64))
def test_zip_with_foreign_members(names: list[str], blob: bytes) -> None:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for n in names:
            zf.writestr(n, blob)
    _accepts_or_own_error(read_recording, _as_file(buf.getvalue(), ".npz"), ScenarioError)
