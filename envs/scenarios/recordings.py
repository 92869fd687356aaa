"""Users' own aircraft recordings: the CSV / NPZ format and its validation (docs/recordings.md).

Columns are named ``<quantity>_<unit>``; the unit is part of the name, so a file declares its
units in its header and is converted to SI here (1 ft = 0.3048 m, 1 g = 9.80665 m/s²):

===========================  ===============================  =================================
quantity                     meaning (body axes x fwd, y right, units allowed
                             z down; pilot station)
===========================  ===============================  =================================
``t``                        time                             ``s``, ``ms``
``fx`` ``fy`` ``fz``         specific force, gravity included ``m_s2``, ``ft_s2``, ``g``
``p`` ``q`` ``r``            body angular rates               ``rad_s``, ``deg_s``
``pdot`` ``qdot`` ``rdot``   body angular accelerations       ``rad_s2``, ``deg_s2``
                             (optional, all three or none)
``phi`` ``theta`` ``psi``    Euler angles, yaw-pitch-roll     ``rad``, ``deg``
                             (optional, all three or none)
===========================  ===============================  =================================

CSV: UTF-8 (a byte-order mark is dropped); ``#`` lines are comments; before the header,
``# name: ...``, ``# family: ...``, ``# source: ...`` and ``# params: {json}`` set the
scenario's metadata. NPZ: one 1-D real array per column, keyed by the column name (or a file
written by :meth:`Scenario.to_npz`). Both are read within :mod:`washout_gym.envs.util.reading`'s
limits (file size, line length, archive members checked by name, type and declared size before
they are read, JSON nesting).

Validation errors (:class:`ScenarioError`) name the file, the line (CSV, 1-based, as an editor
shows it) or sample (NPZ), and the column: empty or truncated file, missing or unknown column,
unknown unit, a value that is not a number or not finite, time not strictly increasing, a gap in
the time base longer than the ``gap_s`` limit, a record shorter than an episode, and
every plausibility check of :mod:`washout_gym.envs.scenarios.validation` (sample period,
specific force peak and median, gravity, rates, angles, consistency of attitude, rates and
angular accelerations), the same checks any :class:`Scenario` passes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from washout_gym.envs.scenarios.attitude import interpolate_euler
from washout_gym.envs.scenarios.record import SOURCES, Scenario
from washout_gym.envs.scenarios.validation import (
    PARAMS_KEY,
    ImplausibleScenario,
    check_time,
    limits_of,
    with_prefix,
)
from washout_gym.envs.util.errors import ScenarioError
from washout_gym.envs.util.reading import (
    check_samples,
    current_limits,
    iter_lines,
    npy_member_names,
    open_archive,
    parse_float,
    parse_json,
    read_npy,
)
from washout_gym.envs.util.text import check_name, number, quote
from washout_gym.envs.util.units import DEG, FT, G0

UNITS: dict[str, dict[str, float]] = {
    "t": {"s": 1.0, "ms": 1e-3},
    **{q: {"m_s2": 1.0, "ft_s2": FT, "g": G0} for q in ("fx", "fy", "fz")},
    **{q: {"rad_s": 1.0, "deg_s": DEG} for q in ("p", "q", "r")},
    **{q: {"rad_s2": 1.0, "deg_s2": DEG} for q in ("pdot", "qdot", "rdot")},
    **{q: {"rad": 1.0, "deg": DEG} for q in ("phi", "theta", "psi")},
}
"""Quantity -> {unit suffix: size of the unit in SI}."""

REQUIRED: tuple[str, ...] = ("t", "fx", "fy", "fz", "p", "q", "r")
OPTIONAL_GROUPS: dict[str, tuple[str, str, str]] = {
    "angular_accel": ("pdot", "qdot", "rdot"),
    "attitude": ("phi", "theta", "psi"),
}
FIELD_QUANTITIES: dict[str, tuple[str, str, str]] = {
    "specific_force": ("fx", "fy", "fz"), "angular_rate": ("p", "q", "r"), **OPTIONAL_GROUPS}
"""Scenario field -> the quantities of its three columns."""

DEFAULT_MIN_DURATION_S = 20.0
"""Shortest record accepted by default [s]: one episode is one scenario (docs/physics.md §8)."""

IRREGULAR_RTOL = 0.01
"""A time base whose every interval is within this fraction of the median one is regular (put on
the exact grid of its mean interval); otherwise it is resampled (:func:`regular_time_base`)."""

TIME_BASE_KEY = "time_base"
"""Key of a scenario's ``params`` saying how an irregular time base was made regular."""

TIME_BASE_FIELDS: tuple[str, ...] = (
    "resampled_to_dt_s", "samples_read", "samples", "interval_min_s", "interval_max_s",
    "jitter_rms", "dropped_samples_est", "method")
"""The keys of that note (:func:`regular_time_base`): numbers, ``method`` a text."""

META_KEYS = ("name", "family", "source", "params")


@dataclass(frozen=True)
class Column:
    """One declared column: its name in the file, quantity, unit and the unit's SI size."""

    name: str
    quantity: str
    unit: str
    scale: float


def parse_column(name: str, where: str) -> Column:
    """``'fx_ft_s2'`` -> Column(quantity 'fx', unit 'ft_s2', scale 0.3048)."""
    clean = name.strip()
    qty, _, unit = clean.partition("_")
    if qty not in UNITS:
        raise ScenarioError(f"{where}: unknown column {quote(clean)}; allowed columns are "
                            f"<quantity>_<unit> with quantity one of {list(UNITS)} "
                            f"(see docs/recordings.md)")
    if unit not in UNITS[qty]:
        raise ScenarioError(f"{where}: column {quote(clean)}: unknown unit {quote(unit)} for "
                            f"{qty!r}; allowed: {[f'{qty}_{u}' for u in UNITS[qty]]}")
    return Column(clean, qty, unit, UNITS[qty][unit])


# ---------------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------------


def read_recording(path: str | Path, *, min_duration_s: float = DEFAULT_MIN_DURATION_S,
                   name: str | None = None, family: str | None = None,
                   plausibility: Mapping[str, Any] | None = None) -> Scenario:
    """Read and validate a recording (``.csv`` or ``.npz``) into a :class:`Scenario` in SI.

    ``name`` / ``family`` override the file's metadata (defaults: the ``# name:`` header or the
    file stem; family ``recordings``). A time axis that does not start at 0 is shifted (the
    offset goes to ``params['t0_s']``); one that is regular to 1 % but not to 1e-6 is put on the
    exact grid of its mean interval; a jittered or gappy one (gaps up to the ``gap_s`` limit) is
    resampled onto the grid of its median interval (:func:`regular_time_base`; what was done
    goes to ``params['time_base']``). Angles are periodic: any real value is accepted and
    wrapped to the principal range. ``plausibility``: explicit allowances for checks of
    :mod:`~washout_gym.envs.scenarios.validation` this flight really fails (kept in the
    scenario's ``params``). A scenario NPZ (:meth:`Scenario.to_npz`) passes the same checks.
    """
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"{p}: recording file not found" if not p.exists() else
                            f"{p}: not a regular file (a folder?); a recording is one .csv or "
                            f".npz file")
    suffix = p.suffix.lower()
    if suffix == ".csv":
        cols, data, lines, meta = _read_csv(p)
    elif suffix == ".npz":
        sc = _maybe_scenario_npz(p)
        if sc is not None:
            return _scenario_npz_as_recording(p, sc, min_duration_s, name, family,
                                              plausibility)
        cols, data, lines, meta = _read_npz_columns(p)
    else:
        raise ScenarioError(f"{p}: unknown recording type {quote(suffix)}; allowed: .csv, "
                            f".npz")
    return _validate(p, cols, data, lines, meta, min_duration_s, name, family, plausibility)


def _read_csv(p: Path) -> tuple[list[Column], np.ndarray, np.ndarray, dict[str, Any]]:
    meta: dict[str, Any] = {}
    header: list[str] | None = None
    header_line = 0
    rows: list[list[float]] = []  # the current chunk; full chunks become arrays
    row_lines: list[int] = []
    chunks: list[np.ndarray] = []
    line_chunks: list[np.ndarray] = []
    count = 0
    cols: list[Column] = []
    max_rows = current_limits().samples
    seen_text = False
    for lineno, raw in iter_lines(p, "recording", ScenarioError):
        line = raw.strip()
        if not line:
            continue
        seen_text = True
        if line.startswith("#"):
            _csv_comment(p, lineno, line, header is not None, header_line, meta)
            continue
        fields = [f.strip() for f in line.split(",")]
        if header is None:
            header, header_line = fields, lineno
            cols = [parse_column(f, f"{p}: line {lineno}") for f in header]
            continue
        rows.append(_csv_row(p, lineno, fields, cols, header_line))
        row_lines.append(lineno)
        count += 1
        if count > max_rows:
            raise ScenarioError(f"{p}: more than {max_rows} rows (limit 'samples' of "
                                f"washout_gym.envs.util.reading)")
        if len(rows) >= _CHUNK_ROWS:  # 8 bytes a value, not a Python float object
            chunks.append(np.array(rows, dtype=np.float64))
            line_chunks.append(np.array(row_lines, dtype=np.int64))
            rows, row_lines = [], []
    if not seen_text:
        raise ScenarioError(f"{p}: the file is empty (expected a header line such as "
                            f"'t_s,fx_m_s2,fy_m_s2,fz_m_s2,p_rad_s,q_rad_s,r_rad_s')")
    if header is None:
        raise ScenarioError(f"{p}: no header line found (only comments)")
    if not count:
        raise ScenarioError(f"{p}: header but no data rows (empty or truncated file)")
    if rows:
        chunks.append(np.array(rows, dtype=np.float64))
        line_chunks.append(np.array(row_lines, dtype=np.int64))
    return cols, np.concatenate(chunks), np.concatenate(line_chunks), meta


_CHUNK_ROWS = 65536


def _csv_comment(p: Path, lineno: int, line: str, after_header: bool, header_line: int,
                 meta: dict[str, Any]) -> None:
    """Read a ``#`` line of a CSV recording: a metadata line (``# key: value``, ``key`` one
    of :data:`META_KEYS`) goes into ``meta``, and is an error after the header (line
    ``header_line``); any other ``#`` line is a comment."""
    key, sep, value = line[1:].partition(":")
    key = key.strip()
    if sep and key in META_KEYS:
        if after_header:
            raise ScenarioError(f"{p}: line {lineno}: metadata line '# {key}:' after "
                                f"the header (line {header_line}); allowed: metadata "
                                f"before the header, plain '#' comments anywhere")
        if key in meta:
            raise ScenarioError(f"{p}: line {lineno}: a second metadata line '# {key}:' "
                                f"(which one is meant?); allowed: each of {list(META_KEYS)} "
                                f"once")
        meta[key] = _meta_value(p, lineno, key, value.strip())


def _csv_row(p: Path, lineno: int, fields: list[str], cols: list[Column],
             header_line: int) -> list[float]:
    """The numbers of a CSV data row, one per header column (``cols``, the header on line
    ``header_line``); an error for a wrong field count or a value that is not a number."""
    if len(fields) != len(cols):
        hint = " (truncated file?)" if len(fields) < len(cols) else ""
        raise ScenarioError(f"{p}: line {lineno}: {len(fields)} fields, the header (line "
                            f"{header_line}) has {len(cols)}{hint}")
    vals = []
    for col, f in zip(cols, fields):
        try:
            vals.append(parse_float(f))  # strict: no PEP 515 underscores
        except ValueError:
            raise ScenarioError(f"{p}: line {lineno}, column {col.name!r}: value "
                                f"{quote(f)} is not a number") from None
    return vals


def _meta_value(p: Path, lineno: int, key: str, value: str) -> Any:
    where = f"{p}: line {lineno}"
    if key == "params":
        v = parse_json(value, f"{where}: '# params:'", ScenarioError)
        if not isinstance(v, dict):
            raise ScenarioError(f"{where}: '# params:' must be a JSON object, got "
                                f"{quote(v)}")
        return v
    if key == "source" and value not in SOURCES:
        raise ScenarioError(f"{where}: '# source: {quote(value)}' is not one of "
                            f"{list(SOURCES)}")
    if not value:
        raise ScenarioError(f"{where}: '# {key}:' has no value")
    try:
        check_name(value, f"'# {key}:'")
    except ValueError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    return value


def _npz_names(p: Path) -> set[str]:
    allowed = npy_member_names(lambda n: None)
    with open_archive(p, "NPZ recording", ScenarioError, allowed) as zf:
        return {n[:-4] for n in zf.namelist()}


def _maybe_scenario_npz(p: Path) -> Scenario | None:
    return Scenario.from_npz(p) if "meta" in _npz_names(p) else None


def _scenario_npz_as_recording(p: Path, sc: Scenario, min_duration_s: float,
                               name: str | None, family: str | None,
                               plausibility: Mapping[str, Any] | None) -> Scenario:
    """A scenario NPZ read as a recording: the recording's own checks too (duration), and
    the caller's name, family and allowances."""
    check_time_base_note(sc.params, str(p))
    changes: dict[str, Any] = {}
    if name:
        changes["name"] = name
    if family:
        changes["family"] = family
    if plausibility:
        changes["params"] = {**sc.params, PARAMS_KEY: {**(sc.params.get(PARAMS_KEY) or {}),
                                                       **plausibility}}
    if changes:
        try:
            sc = sc.replace(**changes)
        except ScenarioError as exc:
            raise with_prefix(exc, str(p)) from None
    if sc.duration_s < min_duration_s:
        raise ScenarioError(f"{p}: the record lasts {number(sc.duration_s)} s ({sc.n} "
                            f"samples), too short to fill an episode; at least "
                            f"{number(min_duration_s)} s needed")
    return sc


def _read_npz_columns(p: Path) -> tuple[list[Column], np.ndarray, np.ndarray, dict[str, Any]]:
    def allowed(name: str) -> str | None:
        parse_column(name, str(p))  # raises naming the column and what is allowed
        return None

    with open_archive(p, "NPZ recording", ScenarioError, npy_member_names(allowed)) as zf:
        names = [n[:-4] for n in zf.namelist()]
        if not names:
            raise ScenarioError(f"{p}: the NPZ file holds no arrays")
        cols = [parse_column(k, str(p)) for k in names]
        cap = current_limits().samples * 8 + 4096  # a column of float64 samples and a header
        for k in names:
            if zf.getinfo(f"{k}.npy").file_size > cap:
                raise ScenarioError(f"{p}: column {quote(k)} declares "
                                    f"{zf.getinfo(f'{k}.npy').file_size} bytes, more than "
                                    f"{current_limits().samples} samples (limit 'samples' of "
                                    f"washout_gym.envs.util.reading)")
        arrays = {k: read_npy(zf, f"{k}.npy", str(p), ScenarioError, kinds="iuf")
                  for k in names}
    lengths = {k: a.shape for k, a in arrays.items()}
    n = None
    for k, a in arrays.items():
        if a.ndim != 1:
            raise ScenarioError(f"{p}: column {k!r} must be a 1-D array, has shape {a.shape}")
        if n is None:
            n = a.shape[0]
        elif a.shape[0] != n:
            raise ScenarioError(f"{p}: columns have different lengths {lengths} "
                                f"(truncated file?)")
    if n is not None and n > current_limits().samples:
        raise ScenarioError(f"{p}: more than {current_limits().samples} samples (limit "
                            f"'samples' of washout_gym.envs.util.reading)")
    data = np.stack([arrays[c.name].astype(np.float64) for c in cols], axis=1)
    # NPZ rows are reported as samples (0-based); there are no line numbers
    return cols, data, -np.arange(data.shape[0]) - 1, {}


def _where(p: Path, lines: np.ndarray, i: int) -> str:
    ln = int(lines[i])
    return f"{p}: line {ln}" if ln > 0 else f"{p}: sample {-ln - 1}"


def _validate(p: Path, cols: list[Column], data: np.ndarray, lines: np.ndarray,
              meta: dict[str, Any], min_duration_s: float, name: str | None,
              family: str | None, plausibility: Mapping[str, Any] | None) -> Scenario:
    by_qty, groups = _column_roles(p, cols)
    bad = ~np.isfinite(data)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        raise ScenarioError(f"{_where(p, lines, i)}, column {cols[j].name!r}: value "
                            f"{number(data[i, j])} is not finite")
    si = data * np.array([c.scale for c in cols])
    n = si.shape[0]
    t = si[:, by_qty["t"]]
    tc = cols[by_qty["t"]].name
    if n < 2:
        raise ScenarioError(f"{p}: only {n} sample; too short for an episode of at least "
                            f"{number(min_duration_s)} s")
    _check_time_steps(p, t, data[:, by_qty["t"]], lines, tc)
    params = dict(meta.get("params", {}))
    check_time_base_note(params, str(p))
    if plausibility:
        params[PARAMS_KEY] = {**(params.get(PARAMS_KEY) or {}), **plausibility}
    limits = limits_of(params, str(p))
    regular = _regular_steps(t)
    if not regular:
        gap = _first_gap(t, limits.gap_s)
        if gap is not None:
            i = gap + 1
            raise ScenarioError(
                f"{_where(p, lines, i)}, column {tc!r}: a gap of {number(t[i] - t[i - 1])} s "
                f"in the time base, from t = {number(data[i - 1, by_qty['t']])} to "
                f"{number(data[i, by_qty['t']])} (file units), longer than the "
                f"{number(limits.gap_s)} s a recording may miss (check 'gap_s': samples are "
                f"interpolated across shorter gaps only); {_allow_hint_gap()}")
    try:  # the sample period before the duration: a unit mix-up explains a "short" record
        check_time(t, limits_of(params, str(p)))
    except ImplausibleScenario as exc:
        raise ImplausibleScenario(f"{p}: column {tc!r}: implausible: {exc}", exc.check) \
            from None
    duration = float(t[-1] - t[0])
    if duration < min_duration_s:
        raise ScenarioError(f"{p}: the record lasts {number(duration)} s ({n} samples), too "
                            f"short to fill an episode; at least {number(min_duration_s)} s "
                            f"needed")
    t0 = float(t[0])
    t = t - t0
    if t0 != 0.0:
        params["t0_s"] = t0
    trios = {f: np.stack([si[:, by_qty[q]] for q in qs], axis=1)
             for f, qs in FIELD_QUANTITIES.items() if all(q in by_qty for q in qs)}
    if regular:
        span = t[-1] / (n - 1)
        if np.max(np.abs(np.diff(t) - span)) > 1e-6 * span:
            t = np.arange(n, dtype=np.float64) * span
    else:
        try:
            t, trios, params[TIME_BASE_KEY] = regular_time_base(t, trios)
        except ScenarioError as exc:  # the samples limit: name the file
            raise ScenarioError(f"{p}: {exc}") from None

    def trio(qs: tuple[str, ...]) -> np.ndarray:
        return trios[next(f for f, fq in FIELD_QUANTITIES.items() if fq == qs)]

    try:
        return Scenario(
            name=name or meta.get("name") or p.stem,
            family=family or meta.get("family") or "recordings",
            source=meta.get("source", "file"),
            t=t,
            specific_force=trio(("fx", "fy", "fz")),
            angular_rate=trio(("p", "q", "r")),
            angular_accel=trio(OPTIONAL_GROUPS["angular_accel"]) if groups["angular_accel"]
            else None,
            attitude=trio(OPTIONAL_GROUPS["attitude"]) if groups["attitude"] else None,
            params=params,
        )
    except ImplausibleScenario as exc:
        raise _locate(p, exc, cols, data, lines, by_qty) from None
    except ScenarioError as exc:
        raise ScenarioError(f"{p}: {exc}") from None


def _column_roles(p: Path, cols: list[Column]) -> tuple[dict[str, int], dict[str, bool]]:
    """Each quantity's column index and, per optional group (:data:`OPTIONAL_GROUPS`),
    whether the recording has it; an error for a quantity given twice, a missing required
    one (:data:`REQUIRED`) or an incomplete group."""
    by_qty: dict[str, int] = {}
    for j, c in enumerate(cols):
        if c.quantity in by_qty:
            raise ScenarioError(f"{p}: columns {cols[by_qty[c.quantity]].name!r} and "
                                f"{c.name!r} both give {c.quantity!r}")
        by_qty[c.quantity] = j
    missing = [q for q in REQUIRED if q not in by_qty]
    if missing:
        raise ScenarioError(f"{p}: missing column(s) {missing} (each as <quantity>_<unit>, "
                            f"e.g. {[f'{q}_{next(iter(UNITS[q]))}' for q in missing]}); "
                            f"present: {[c.name for c in cols]}")
    groups: dict[str, bool] = {}
    for gname, members in OPTIONAL_GROUPS.items():
        have = [q for q in members if q in by_qty]
        if have and len(have) != 3:
            lack = [q for q in members if q not in by_qty]
            raise ScenarioError(f"{p}: optional {gname} columns must come as all of "
                                f"{list(members)} or none; missing column(s) {lack}")
        groups[gname] = bool(have)
    return by_qty, groups


def _check_time_steps(p: Path, t: np.ndarray, raw_t: np.ndarray, lines: np.ndarray,
                      tc: str) -> None:
    """An error unless the time ``t`` [s] (``raw_t`` as the file has it, column ``tc``)
    strictly increases."""
    steps = np.diff(t)
    nonmono = np.flatnonzero(steps <= 0.0)
    if nonmono.size:
        i = int(nonmono[0]) + 1
        raise ScenarioError(f"{_where(p, lines, i)}, column {tc!r}: time "
                            f"{number(raw_t[i])} does not increase (previous "
                            f"{number(raw_t[i - 1])}); time must be strictly "
                            f"increasing")


def _regular_steps(t: np.ndarray) -> bool:
    """Whether every interval of ``t`` [s] is within :data:`IRREGULAR_RTOL` of the median."""
    steps = np.diff(t)
    med = float(np.median(steps))
    return bool(np.all(np.abs(steps - med) <= IRREGULAR_RTOL * med))


def _first_gap(t: np.ndarray, gap_s: float) -> int | None:
    """Index of the first interval of ``t`` longer than ``gap_s`` [s], or None."""
    over = np.flatnonzero(np.diff(t) > gap_s)
    return int(over[0]) if over.size else None


def _allow_hint_gap() -> str:
    return (f"if the flight really is so, allow it explicitly with params "
            f"{{{PARAMS_KEY!r}: {{'gap_s': ...}}}}, or split the file at the gap")


def check_time_base_note(params: Mapping[str, Any], where: str) -> None:
    """A :class:`ScenarioError` naming ``where`` unless ``params`` has no
    :data:`TIME_BASE_KEY` or holds there the note :func:`regular_time_base` writes (its keys
    :data:`TIME_BASE_FIELDS`: numbers, ``method`` a text). A recording carries the note when it
    was written from a resampled one (``Scenario.to_csv``); the import summary and the
    evaluation report print it, so a note a file made up must not reach them."""
    if TIME_BASE_KEY not in params:
        return
    note = params[TIME_BASE_KEY]
    ok = isinstance(note, Mapping) and set(note) == set(TIME_BASE_FIELDS) and all(
        isinstance(note[k], str) if k == "method" else
        isinstance(note[k], (int, float)) and not isinstance(note[k], bool)
        for k in TIME_BASE_FIELDS)
    if not ok:
        raise ScenarioError(f"{where}: params[{TIME_BASE_KEY!r}] = {quote(note)} is not "
                            f"allowed: that key holds the note washout-gym writes when it "
                            f"resamples an irregular time base (docs/recordings.md, Time "
                            f"bases); expected a mapping of exactly {list(TIME_BASE_FIELDS)} "
                            f"(numbers, 'method' a text), or no {TIME_BASE_KEY!r} key")


def regular_time_base(t: np.ndarray, fields: Mapping[str, np.ndarray]
                      ) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, Any]]:
    """A jittered or gappy time base ``t`` [s, from 0, strictly increasing] and the fields
    sampled on it -> the same on a regular grid whose step is the median interval (from 0 to
    at most the last sample), and what was done (for the scenario's ``params``).

    Forces, rates and angular accelerations are interpolated linearly; the attitude as a
    rotation (:func:`~washout_gym.envs.scenarios.attitude.interpolate_euler`: unit
    quaternions, so a wrap of an angle is no jump). Gaps longer than the plausibility limit
    ``gap_s`` are refused before this is called."""
    steps = np.diff(t)
    dt = float(np.median(steps))
    m = int(np.floor(t[-1] / dt * (1.0 + 1e-12))) + 1
    check_samples(m, f"the regular time base (step {number(dt)} s, the median interval) "
                     f"would have", ScenarioError)  # before allocating: a user's limit only
    grid = np.arange(m, dtype=np.float64) * dt
    out = {}
    for f, v in fields.items():
        if f == "attitude":
            out[f] = interpolate_euler(grid, t, v)
        else:
            out[f] = np.stack([np.interp(grid, t, v[:, j]) for j in range(v.shape[1])], axis=1)
    dropped = int(np.sum(np.maximum(np.rint(steps / dt) - 1.0, 0.0)))
    note = {"resampled_to_dt_s": dt, "samples_read": int(t.shape[0]), "samples": m,
            "interval_min_s": float(steps.min()), "interval_max_s": float(steps.max()),
            "jitter_rms": float(np.sqrt(np.mean((steps / dt - np.rint(steps / dt)) ** 2))),
            "dropped_samples_est": dropped,
            "method": "linear per channel; attitude as unit quaternions"}
    return grid, out, note


def _locate(p: Path, exc: ImplausibleScenario, cols: list[Column], data: np.ndarray,
            lines: np.ndarray, by_qty: dict[str, int]) -> ScenarioError:
    """The plausibility error of a recording, located at its line (sample) and column, with
    the value as the file has it."""
    detail = str(exc).split(": ", 1)[1] if ": " in str(exc) else str(exc)
    if exc.field in FIELD_QUANTITIES and exc.axis is not None:
        j = by_qty[FIELD_QUANTITIES[exc.field][exc.axis]]
        c = cols[j]
        if exc.sample is not None:
            i = exc.sample
            return ImplausibleScenario(
                f"{_where(p, lines, i)}, column {c.name!r}: value {number(data[i, j])} "
                f"{c.unit} is implausible: {detail}", exc.check, exc.field, exc.axis, i)
        return ImplausibleScenario(f"{p}: column {c.name!r}: implausible: {detail}",
                                   exc.check, exc.field, exc.axis)
    if exc.field in FIELD_QUANTITIES:
        names = [cols[by_qty[q]].name for q in FIELD_QUANTITIES[exc.field] if q in by_qty]
        return ImplausibleScenario(f"{p}: columns {names}: implausible: {detail}", exc.check,
                                   exc.field)
    return ImplausibleScenario(f"{p}: implausible: {detail}", exc.check)
