"""Bounded reading of files that come from outside (configs, recordings, NPZ archives,
checkpoint metadata): every reader of washout-gym goes through here.

What a file may cost is capped *before* it is paid: a file's size before it is read, a line's
length while it is read, an archive member's declared size and type before it is decompressed,
the nesting of JSON and the expanded size of YAML (aliases) after parsing but before anything
walks it. Parsers are strict where the standard ones are lenient: a duplicate key in a JSON
object or YAML mapping is an error (not "the last one wins"), ``NaN`` / ``Infinity`` are not
JSON, an object array (pickled Python objects) or a complex array in an NPZ is refused with a
message saying so. A UTF-8 byte-order mark at the start of a text file is dropped.

The limits are :class:`ReadLimits`; the defaults suit every shipped file with a wide margin.
Change them for a block of code with ``with read_limits(file_bytes=2 * 2**30): ...`` or for a
process with the environment variable ``WASHOUT_GYM_LIMITS="file_bytes=2e9,line_chars=1e6"``.
Every error names the file, the limit and how to raise it.
"""

from __future__ import annotations

import contextlib
import contextvars
import copy
import dataclasses
import json
import math
import os
import re
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
import yaml

from washout_gym.envs.util.errors import ConfigError, WashoutGymError
from washout_gym.envs.util.lru import BoundedLRU
from washout_gym.envs.util.text import quote

ENV_VAR = "WASHOUT_GYM_LIMITS"

MiB = 2**20


@dataclass(frozen=True)
class ReadLimits:
    """What reading one file may cost.

    file_bytes: size of a text data file (a CSV recording, a pose file) [bytes];
    config_bytes: size of a YAML / JSON config or metadata file or member [bytes];
    line_chars: length of one text line [characters];
    json_depth: nesting of JSON values (objects and arrays);
    yaml_values: values a YAML document expands to (aliases counted as often as used);
    archive_bytes: size of an archive (NPZ, checkpoint zip) on disk, and the declared size of
        all its members together [bytes];
    array_bytes: declared size of one member of an archive [bytes];
    archive_members: members of one archive;
    samples: samples (rows) of one recording.
    """

    file_bytes: int = 256 * MiB
    config_bytes: int = 8 * MiB
    line_chars: int = 100_000
    json_depth: int = 64
    yaml_values: int = 1_000_000
    archive_bytes: int = 4096 * MiB
    array_bytes: int = 1024 * MiB
    archive_members: int = 256
    samples: int = 10_000_000

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"read limit {f.name!r}: value {quote(v)} is not allowed; "
                                  f"expected a positive integer")


MAX_LIMIT = 1e15
"""Largest value a limit may be given in ``$WASHOUT_GYM_LIMITS`` (a petabyte, a 10^15-row
recording: no limit a machine could reach, but a number)."""


def parse_float(text: str) -> float:
    """A number written in ``text`` by the one strict grammar of numbers in users' text files
    (CSV recordings, pose files, ``$WASHOUT_GYM_LIMITS``): ASCII digits, an optional sign,
    decimal point and exponent (``-1.5``, ``2e-3``, ``.5``), or ``nan`` / ``inf`` (left for the
    caller's finiteness check). What Python's ``float()`` also takes is refused with a
    ValueError: PEP 515 underscores (``1_5`` is not 15), other scripts' digits (``١٢``),
    surrounding whitespace."""
    if not text.isascii() or "_" in text or text != text.strip() or not text:
        raise ValueError(f"not a number: {quote(text)}")
    return float(text)


def _from_env() -> ReadLimits:
    text = os.environ.get(ENV_VAR, "").strip()
    if not text:
        return ReadLimits()
    names = [f.name for f in dataclasses.fields(ReadLimits)]
    changes: dict[str, int] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key = key.strip()
        try:
            number = parse_float(value.strip())
        except ValueError:
            number = math.nan
        if not sep or key not in names or not math.isfinite(number) or number < 1 or \
                number != int(number) or number > MAX_LIMIT:
            raise ConfigError(f"${ENV_VAR}: item {quote(item.strip())} is not allowed; "
                              f"expected NAME=POSITIVE_INTEGER (at most {MAX_LIMIT:.0e}; "
                              f"'inf' is not a limit) with NAME one of {names}")
        changes[key] = int(number)
    return ReadLimits(**changes)


_CURRENT: contextvars.ContextVar[ReadLimits | None] = contextvars.ContextVar(
    "washout_gym_read_limits", default=None)


def current_limits() -> ReadLimits:
    """The limits in force: those of the innermost :func:`read_limits` block, else
    ``$WASHOUT_GYM_LIMITS`` over the defaults."""
    lim = _CURRENT.get()
    if lim is None:
        lim = _from_env()
        _CURRENT.set(lim)
    return lim


@contextlib.contextmanager
def read_limits(**changes: int) -> Iterator[ReadLimits]:
    """Change some limits (keyword = :class:`ReadLimits` field) inside a ``with`` block."""
    lim = dataclasses.replace(current_limits(), **changes)
    token = _CURRENT.set(lim)
    try:
        yield lim
    finally:
        _CURRENT.reset(token)


def _hint(field: str) -> str:
    return (f"(limit {field!r}; raise it with `with read_limits({field}=...)` or "
            f"${ENV_VAR}={field}=...)")


ErrorType = type[WashoutGymError]


# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------

def check_file(path: str | Path, what: str, error: ErrorType, max_bytes: int,
               field: str) -> Path:
    """``path`` if it is a regular file of at most ``max_bytes``, else ``error``."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise error(f"{quote(str(p))}: cannot read {what}: file not found") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL character in the path
        raise error(f"{quote(str(p))}: cannot read {what}: "
                    f"{getattr(exc, 'strerror', None) or exc}") from None
    import stat as stat_mod

    if not stat_mod.S_ISREG(st.st_mode):
        raise error(f"{p}: {what} is not a regular file")
    if st.st_size > max_bytes:
        raise error(f"{p}: {what} is {st.st_size} bytes, more than the {max_bytes} allowed "
                    f"{_hint(field)}")
    return p


def read_bytes(path: str | Path, what: str, error: ErrorType, *, config: bool = False) -> bytes:
    """The bytes of a file no larger than the ``file_bytes`` (``config_bytes`` with
    ``config``) limit."""
    lim = current_limits()
    field = "config_bytes" if config else "file_bytes"
    cap = getattr(lim, field)
    p = check_file(path, what, error, cap, field)
    try:
        with open(p, "rb") as fh:
            data = fh.read(cap + 1)
    except OSError as exc:
        raise error(f"{p}: cannot read {what}: {exc.strerror or exc}") from None
    if len(data) > cap:  # grew while being read
        raise error(f"{p}: {what} is more than the {cap} bytes allowed {_hint(field)}")
    return data


def decode_text(data: bytes, where: str, what: str, error: ErrorType) -> str:
    """UTF-8 (a leading byte-order mark dropped), with line length checked."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{where}: {what} is not UTF-8 text (byte {exc.start}: "
                    f"{quote(data[exc.start:exc.start + 8])})") from None
    _check_line_lengths(text, where, error)
    return text


def _check_line_lengths(text: str, where: str, error: ErrorType) -> None:
    cap = current_limits().line_chars
    if len(text) <= cap:
        return
    start = 0
    lineno = 1
    n = len(text)
    while start < n:
        end = text.find("\n", start)
        end = n if end < 0 else end
        if end - start > cap:
            raise error(f"{where}: line {lineno} is longer than the {cap} characters "
                        f"allowed {_hint('line_chars')}")
        start = end + 1
        lineno += 1


def read_text(path: str | Path, what: str, error: ErrorType, *, config: bool = False) -> str:
    """A UTF-8 text file under the size and line-length limits."""
    return decode_text(read_bytes(path, what, error, config=config), str(path), what, error)


def iter_lines(path: str | Path, what: str, error: ErrorType) -> Iterator[tuple[int, str]]:
    """``(line number, line)`` of a UTF-8 text file, read one line at a time (a byte-order mark
    dropped, newlines stripped): a line over ``line_chars`` stops the reading at once."""
    lim = current_limits()
    p = check_file(path, what, error, lim.file_bytes, "file_bytes")
    try:
        fh = open(p, encoding="utf-8-sig", newline=None)
    except OSError as exc:
        raise error(f"{p}: cannot read {what}: {exc.strerror or exc}") from None
    with fh:
        lineno = 0
        while True:
            try:
                line = fh.readline(lim.line_chars + 1)
            except UnicodeDecodeError as exc:
                raise error(f"{p}: line {lineno + 1}: {what} is not UTF-8 text "
                            f"({exc.reason})") from None
            except OSError as exc:
                raise error(f"{p}: cannot read {what}: {exc.strerror or exc}") from None
            if not line:
                return
            lineno += 1
            body = line[:-1] if line.endswith("\n") else line
            if len(body) > lim.line_chars:
                raise error(f"{p}: line {lineno} is longer than the {lim.line_chars} "
                            f"characters allowed {_hint('line_chars')}")
            yield lineno, body


# ---------------------------------------------------------------------------------------------
# JSON and YAML
# ---------------------------------------------------------------------------------------------

def parse_json(text: str, where: str, error: ErrorType) -> Any:
    """Strict JSON: duplicate keys, ``NaN`` / ``Infinity`` and nesting beyond ``json_depth``
    are errors naming ``where``."""
    lim = current_limits()
    if len(text) > lim.config_bytes:
        raise error(f"{where}: JSON text of {len(text)} characters is more than the "
                    f"{lim.config_bytes} allowed {_hint('config_bytes')}")

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in items:
            if k in out:
                raise error(f"{where}: duplicate key {quote(k)} in a JSON object (which value "
                            f"is meant?); allowed: each key once")
            out[k] = v
        return out

    def constant(name: str) -> Any:
        raise error(f"{where}: {name} is not a JSON number; allowed: finite numbers")

    try:
        value = json.loads(text, object_pairs_hook=pairs, parse_constant=constant)
    except RecursionError:
        raise error(f"{where}: JSON nested more than {lim.json_depth} levels deep "
                    f"{_hint('json_depth')}") from None
    except WashoutGymError:
        raise
    except json.JSONDecodeError as exc:
        raise error(f"{where}: not valid JSON: {exc.msg} at line {exc.lineno} column "
                    f"{exc.colno}") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise error(f"{where}: not valid JSON: {quote(str(exc))}") from None
    depth = nesting_depth(value, lim.json_depth + 1)
    if depth > lim.json_depth:
        raise error(f"{where}: JSON nested more than {lim.json_depth} levels deep "
                    f"{_hint('json_depth')}")
    return value


def read_json(path: str | Path, what: str, error: ErrorType) -> Any:
    """A JSON file read with :func:`read_text` and :func:`parse_json`."""
    return parse_json(read_text(path, what, error, config=True), str(path), error)


def nesting_depth(value: Any, stop: int) -> int:
    """Nesting depth of lists / dicts in ``value`` (a scalar is 0), counted without recursion
    and no further than ``stop``."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    seen: set[int] = set()
    while stack:
        v, d = stack.pop()
        if isinstance(v, (list, tuple, dict)):
            d += 1
            if d > deepest:
                deepest = d
                if deepest >= stop:
                    return deepest
            if id(v) in seen:
                continue
            seen.add(id(v))
            items = v.values() if isinstance(v, dict) else v
            stack.extend((x, d) for x in items if isinstance(x, (list, tuple, dict)))
    return deepest


def expanded_size(value: Any, cap: int) -> int:
    """How many values ``value`` holds when every shared (aliased) part is counted as often as
    it is referenced, computed on the shared structure (never expanded), stopping past
    ``cap``. A structure that contains itself counts as more than ``cap``."""
    memo: dict[int, int] = {}
    active: set[int] = set()

    def size(v: Any) -> int:
        if not isinstance(v, (list, dict)):
            return 1
        key = id(v)
        if key in memo:
            return memo[key]
        if key in active:
            return cap + 1
        active.add(key)
        total = 1
        for x in (v.values() if isinstance(v, dict) else v):
            total += size(x)
            if total > cap:
                break
        active.discard(key)
        memo[key] = total
        return total

    try:
        return size(value)
    except RecursionError:
        return cap + 1


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader (no Python tags) that refuses duplicate mapping keys."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode,
                       deep: bool = False) -> Any:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue
        key = loader.construct_object(key_node, deep=True)
        try:
            hashable = hash(key) is not None
        except TypeError:
            hashable = False
        if hashable and key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {quote(key)} (first at line {seen[key]}); "
                            f"allowed: each key once", key_node.start_mark)
        if hashable:
            seen[key] = key_node.start_mark.line + 1
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_StrictLoader.add_constructor("tag:yaml.org,2002:map", _construct_mapping)

_INT_TAG, _FLOAT_TAG = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float"
# numbers as they look (the strict grammar of parse_float, YAML spellings of inf / nan): PyYAML's
# YAML 1.1 resolvers read `1_000` as 1000, `1:30` as 90, `010` as 8 and `0x1F` as 31; here the
# first two are text (and so refused where a number is expected), `010` is 10, and `1e-3` (text
# in YAML 1.1) is the number it looks like
_StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in (_INT_TAG, _FLOAT_TAG)]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_StrictLoader.add_implicit_resolver(_INT_TAG, re.compile(r"^[-+]?[0-9]+$"),
                                    list("-+0123456789"))
_StrictLoader.add_implicit_resolver(
    _FLOAT_TAG, re.compile(r"^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+|[0-9]+)[eE][-+]?[0-9]+"
                           r"|[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)"
                           r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    return int(loader.construct_scalar(node))  # decimal only: "010" is 10, not 8


_StrictLoader.add_constructor(_INT_TAG, _construct_int)


def parse_yaml(text: str, where: str, error: ErrorType) -> Any:
    """Strict, bounded YAML: safe tags only, no duplicate keys, at most ``yaml_values``
    values after alias expansion, nesting within the interpreter's limits."""
    lim = current_limits()
    key = (text, lim)
    hit = _PARSED.get(key)
    if hit is not None:
        return copy.deepcopy(hit)
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except RecursionError:
        raise error(f"{where}: YAML nested too deeply to read") from None
    except WashoutGymError:
        raise
    except yaml.YAMLError as exc:
        raise error(f"{where}: not valid YAML: {_yaml_message(exc)}") from None
    except (ValueError, TypeError, OverflowError) as exc:  # e.g. a 10,000-digit integer
        raise error(f"{where}: not valid YAML: {quote(str(exc))}") from None
    if expanded_size(data, lim.yaml_values) > lim.yaml_values:
        raise error(f"{where}: the YAML document expands to more than {lim.yaml_values} "
                    f"values (aliases counted as often as they are used, or a structure that "
                    f"contains itself) {_hint('yaml_values')}")
    if nesting_depth(data, lim.json_depth + 1) > lim.json_depth:
        raise error(f"{where}: YAML nested more than {lim.json_depth} levels deep "
                    f"{_hint('json_depth')}")
    _PARSED.put(key, copy.deepcopy(data), len(text))
    return data


_PARSED_TEXT_CHARS = 4 << 20
"""The bound of :data:`_PARSED`: the summed length of the documents' texts [characters]."""

_PARSED = BoundedLRU(lambda: _PARSED_TEXT_CHARS)
"""Documents :func:`parse_yaml` accepted, by their text and the limits in force (the config
files an env construction reads are parsed once per process: the scenario library's took
~0.1 s each time); each caller gets its own deep copy. Sizes: the texts' lengths."""


def forget_parsed() -> None:
    """Empty :func:`parse_yaml`'s memo of accepted documents (for a cold measurement)."""
    _PARSED.clear()


def _yaml_message(exc: yaml.YAMLError) -> str:
    text = str(exc)
    return text if len(text) <= 600 else text[:600] + " ..."


# ---------------------------------------------------------------------------------------------
# Archives (NPZ, Stable-Baselines3 zips)
# ---------------------------------------------------------------------------------------------

@contextlib.contextmanager
def open_archive(path: str | Path, what: str, error: ErrorType,
                 allowed: Callable[[str], str | None]) -> Iterator[zipfile.ZipFile]:
    """Open a zip archive after checking its members against the limits and ``allowed``
    (member name -> None if allowed, else the reason it is not), before anything is
    decompressed."""
    lim = current_limits()
    p = check_file(path, what, error, lim.archive_bytes, "archive_bytes")
    try:
        zf = zipfile.ZipFile(p)
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        raise error(f"{p}: not a readable {what} (empty, truncated or not a zip archive: "
                    f"{exc})") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > lim.archive_members:
            raise error(f"{p}: {what} has {len(infos)} members, more than the "
                        f"{lim.archive_members} allowed {_hint('archive_members')}")
        names = [info.filename for info in infos]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise error(f"{p}: {what} has member(s) {quote(dup)} more than once (which one "
                        f"is meant?)")
        total = sum(info.file_size for info in infos)
        if total > lim.archive_bytes:
            raise error(f"{p}: {what} declares {total} bytes of content, more than the "
                        f"{lim.archive_bytes} allowed {_hint('archive_bytes')}")
        for info in infos:
            reason = allowed(info.filename)
            if reason is not None:
                raise error(f"{p}: {what} member {quote(info.filename)} is not allowed: "
                            f"{reason}")
            if info.file_size > lim.array_bytes:
                raise error(f"{p}: {what} member {quote(info.filename)} declares "
                            f"{info.file_size} bytes, more than the {lim.array_bytes} allowed "
                            f"{_hint('array_bytes')}")
        yield zf


def read_member(zf: zipfile.ZipFile, name: str, where: str, error: ErrorType) -> bytes:
    """The bytes of an archive member (its declared size was checked by
    :func:`open_archive`; no more than that is ever decompressed)."""
    try:
        return zf.read(name)
    except KeyError:
        raise error(f"{where}: member {quote(name)} missing") from None
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, RuntimeError) as exc:
        raise error(f"{where}: member {quote(name)} is damaged: {exc}") from None


ARRAY_KINDS = {"b": "booleans", "i": "integers", "u": "unsigned integers", "f": "floats",
               "c": "complex numbers", "U": "text", "S": "bytes", "O": "Python objects",
               "V": "records", "M": "dates", "m": "time spans"}


def read_npy(zf: zipfile.ZipFile, name: str, where: str, error: ErrorType,
             kinds: str = "biuf") -> np.ndarray:
    """One ``.npy`` member, its header checked first: dtype kind in ``kinds`` (object arrays,
    which need pickle, are always refused), data size as declared."""
    label = name[:-4] if name.endswith(".npy") else name
    try:
        with zf.open(name) as fh:
            shape, fortran, dtype = _npy_header(fh)
            if dtype.kind == "O" or dtype.hasobject:
                raise error(f"{where}: array {quote(label)} holds Python objects (dtype "
                            f"object, which would need pickle to read); allowed: arrays of "
                            f"{_kinds_text(kinds)}")
            if dtype.kind not in kinds:
                raise error(f"{where}: array {quote(label)} holds "
                            f"{ARRAY_KINDS.get(dtype.kind, str(dtype))} (dtype {dtype}); "
                            f"allowed: {_kinds_text(kinds)}")
            count = int(np.prod(shape, dtype=np.int64)) if shape else 1
            nbytes = count * dtype.itemsize
            declared = zf.getinfo(name).file_size
            if nbytes > declared:
                raise error(f"{where}: array {quote(label)} declares shape {shape} "
                            f"({nbytes} bytes) but its member holds {declared} bytes "
                            f"(damaged file?)")
            raw = fh.read(nbytes)
    except WashoutGymError:
        raise
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, RuntimeError) as exc:
        raise error(f"{where}: array {quote(label)} is damaged or truncated: {exc}") from None
    if len(raw) != nbytes:
        raise error(f"{where}: array {quote(label)} is truncated ({len(raw)} of {nbytes} "
                    f"bytes)")
    arr = np.frombuffer(raw, dtype=dtype, count=count)
    return arr.reshape(shape, order="F" if fortran else "C").copy()


def _npy_header(fh: IO[bytes]) -> tuple[tuple[int, ...], bool, np.dtype]:
    fmt = np.lib.format
    version = fmt.read_magic(fh)
    if version == (1, 0):
        shape, fortran, dtype = fmt.read_array_header_1_0(fh)
    elif version == (2, 0):
        shape, fortran, dtype = fmt.read_array_header_2_0(fh)
    else:
        raise ValueError(f"unsupported .npy format version {version}")
    return tuple(int(s) for s in shape), bool(fortran), np.dtype(dtype)


def _kinds_text(kinds: str) -> str:
    return ", ".join(ARRAY_KINDS[k] for k in kinds)


def npy_member_names(allowed_names: Callable[[str], str | None]) -> Callable[[str], str | None]:
    """An ``allowed`` check for :func:`open_archive` of an NPZ: every member is
    ``<name>.npy`` and ``allowed_names(name)`` is None."""
    def check(member: str) -> str | None:
        if not member.endswith(".npy") or "/" in member:
            return "an NPZ holds only '<name>.npy' arrays"
        return allowed_names(member[:-4])
    return check


def check_samples(count: int, where: str, error: ErrorType) -> None:
    """``error`` if a time history of ``count`` samples (about 100 bytes each over a
    scenario's channels) would pass the ``samples`` limit: checked before a grid is allocated
    by whatever resamples (the simulator's step, a jittered time base onto a regular one). A
    resource limit is the user's, through ``$WASHOUT_GYM_LIMITS`` or :func:`read_limits`; a
    file's plausibility allowances (its ``# params``) never raise it."""
    cap = current_limits().samples
    if count > cap:
        raise error(f"{where}: {count} samples, more than the {cap} allowed (limit 'samples', "
                    f"about {96 * cap / 2**30:.1f} GiB of time history at that size; a "
                    f"recording's '# params' plausibility allowances never raise it: raise it "
                    f"yourself with ${ENV_VAR}=samples=N or read_limits(samples=N))")


# ---------------------------------------------------------------------------------------------
# Numbers in parsed data
# ---------------------------------------------------------------------------------------------

def real_array(value: Any, where: str, error: ErrorType, ndim: int | None = None
               ) -> np.ndarray:
    """``value`` (nested lists from JSON or YAML) as a float64 array, strictly: every leaf a
    real number as written (an int or a float; not a string such as ``"0.5"``, not
    ``true``, not ``null``), finite, the nesting rectangular and of ``ndim`` levels if given;
    anything else is ``error`` naming ``where`` and the first offending value."""
    flat: list[float] = []
    stack: list[tuple[Any, tuple[int, ...]]] = [(value, ())]
    shape: list[int | None] = []
    leaf_depths: set[int] = set()
    while stack:
        v, at = stack.pop()
        depth = len(at)
        if isinstance(v, (list, tuple)):
            while len(shape) <= depth:
                shape.append(None)
            if shape[depth] is None:
                shape[depth] = len(v)
            elif shape[depth] != len(v):
                raise error(f"{where}: the nested lists are not rectangular (a list of "
                            f"{len(v)} where one of {shape[depth]} was expected at "
                            f"position {list(at)})")
            stack.extend((x, (*at, i)) for i, x in reversed(list(enumerate(v))))
            continue
        leaf_depths.add(depth)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise error(f"{where}: value {quote(v)} at position {list(at)} is not allowed; "
                        f"expected a real number (written as a number, not a string)")
        try:
            x = float(v)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise error(f"{where}: value {quote(v)} at position {list(at)} is not a finite "
                        f"number")
        flat.append(x)
    dims = tuple(s for s in shape if s is not None)
    if len(leaf_depths) > 1 or (leaf_depths and leaf_depths != {len(dims)}) or \
            len(flat) != math.prod(dims):
        raise error(f"{where}: the nested lists are not rectangular (numbers and lists mixed "
                    f"at one level)")
    if ndim is not None and len(dims) != ndim:
        raise error(f"{where}: expected {ndim} level(s) of lists of numbers, got "
                    f"{len(dims)}")
    return np.asarray(flat, dtype=np.float64).reshape(dims)
