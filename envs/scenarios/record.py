"""The scenario record: one aircraft-motion time history at the pilot station (docs/physics.md §7).

A :class:`Scenario` is immutable (frozen dataclass, read-only arrays, read-only params) and
carries everything the washout needs from the aircraft side:

======================  =========  ===============================================================
field                   shape      unit and frame
======================  =========  ===============================================================
``t``                   (N,)       time [s], uniform grid starting at 0
``specific_force``      (N, 3)     f = a - g at the pilot station [m/s², aircraft body axes x fwd,
                                   y right, z down], gravity included: at rest and level
                                   f = (0, 0, -9.80665) (docs/physics.md §2)
``angular_rate``        (N, 3)     body rates (p, q, r) [rad/s, body axes]
``angular_accel``       (N, 3)|-   body angular accelerations (pdot, qdot, rdot) [rad/s²], or None
``attitude``            (N, 3)|-   Euler angles (phi, theta, psi) [rad], yaw-pitch-roll order,
                                   principal range (phi, psi in [-pi, pi], theta in
                                   [-pi/2, pi/2]; any real angle is wrapped to it), or None
======================  =========  ===============================================================

plus ``name``, ``family``, ``source`` (``"synthetic"``, ``"jsbsim"`` or ``"file"``) and
``params``, the parameters that made it (JSON-compatible values).

Every scenario, however it is made (in code, from a recording, from a scenario NPZ, from the
cache), passes the same checks when it is constructed: its structure here, its plausibility as
aircraft motion in SI units in :mod:`washout_gym.envs.scenarios.validation` (explicit
allowances in ``params["plausibility"]``), and its name and family are printable names
(:func:`washout_gym.envs.util.text.check_name`).

Files: :meth:`Scenario.to_npz` / :meth:`Scenario.from_npz` (exact, with a SHA-256 digest that is
checked on load; members checked by name, type and declared size before they are read) and
:meth:`Scenario.to_csv` (the recording format of ``docs/recordings.md``, SI columns written with
17 significant digits, so reading it back with
:func:`~washout_gym.envs.scenarios.recordings.read_recording` is exact too).
"""

from __future__ import annotations

import hashlib
import io
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.scenarios.attitude import interpolate_euler, principal_euler
from washout_gym.envs.scenarios.validation import (
    ImplausibleScenario,
    check_plausible,
    limits_of,
    with_prefix,
)
from washout_gym.envs.util.errors import ScenarioError
from washout_gym.envs.util.io import atomic_write_bytes
from washout_gym.envs.util.reading import (
    check_samples,
    current_limits,
    nesting_depth,
    npy_member_names,
    open_archive,
    parse_json,
    read_npy,
)
from washout_gym.envs.util.text import check_name, number, quote
from washout_gym.envs.util.units import G0

Array = NDArray[np.float64]

SOURCES: tuple[str, ...] = ("synthetic", "jsbsim", "file")
"""Where a scenario comes from."""

NPZ_FORMAT = "washout-gym-scenario/1"
"""Format tag written into every scenario NPZ file."""

_TIME_RTOL = 1e-6
"""Allowed relative deviation of a sample interval from the mean one on a 'uniform' grid."""


def _freeze_params(params: Mapping[str, Any], where: str) -> Mapping[str, Any]:
    """A read-only, JSON-normalised copy of ``params`` (tuples become lists, numpy scalars
    become Python numbers), so that what is saved is what is held. Nesting and size are
    bounded like any JSON washout-gym reads."""
    if not isinstance(params, Mapping):
        raise ScenarioError(f"{where}: params must be a mapping, got {quote(params)}")
    lim = current_limits()
    if nesting_depth(params, lim.json_depth + 1) > lim.json_depth:
        raise ScenarioError(f"{where}: params nested more than {lim.json_depth} levels deep")
    try:
        text = json.dumps(params, sort_keys=True, default=_json_default, allow_nan=False)
    except (TypeError, ValueError, RecursionError) as exc:
        raise ScenarioError(f"{where}: params must be JSON-compatible (finite numbers, "
                            f"strings, lists, mappings with string keys): {exc}") from None
    return MappingProxyType(parse_json(text, f"{where}: params", ScenarioError))


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"{type(o).__name__} is not JSON-serialisable")


def _as_array(name: str, a: Any, shape_tail: tuple[int, ...], n: int | None) -> Array:
    arr = np.array(a, dtype=np.float64, copy=True, order="C")
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = "(N,)" if not shape_tail else f"(N, {shape_tail[0]})"
        raise ScenarioError(f"scenario field {name!r} must have shape {want}, got {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ScenarioError(f"scenario field {name!r} has {arr.shape[0]} samples, t has {n}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero((~np.isfinite(arr.reshape(arr.shape[0], -1))).any(axis=1))[0])
        raise ScenarioError(f"scenario field {name!r} has a non-finite value at sample {bad}")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class Scenario:
    """One aircraft-motion scenario at the pilot station; see the module docstring for the
    units and frames of every field. Compare two scenarios with :meth:`identical` (bit for bit)
    or :meth:`digest`."""

    name: str
    family: str
    source: str
    t: Array
    specific_force: Array
    angular_rate: Array
    angular_accel: Array | None = None
    attitude: Array | None = None
    params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        try:
            check_name(self.name, "scenario name")
            check_name(self.family, f"scenario {self.name!r}: family")
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
        if self.source not in SOURCES:
            raise ScenarioError(f"scenario {self.name!r}: source {quote(self.source)} is not "
                                f"one of {list(SOURCES)}")
        t = _as_array("t", self.t, (), None)
        n = t.shape[0]
        if n < 2:
            raise ScenarioError(f"scenario {self.name!r}: needs at least 2 samples, got {n}")
        if t[0] != 0.0:
            raise ScenarioError(f"scenario {self.name!r}: t must start at 0 s, starts at "
                                f"{quote(t[0])}")
        steps = np.diff(t)
        if np.any(steps <= 0.0):
            raise ScenarioError(f"scenario {self.name!r}: t is not strictly increasing at "
                                f"sample {int(np.flatnonzero(steps <= 0.0)[0]) + 1}")
        mean = (t[-1] - t[0]) / (n - 1)
        if np.max(np.abs(steps - mean)) > _TIME_RTOL * mean + 1e-12:
            raise ScenarioError(f"scenario {self.name!r}: t is not a uniform grid (intervals "
                                f"{steps.min():.6g}..{steps.max():.6g} s)")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "specific_force",
                           _as_array("specific_force", self.specific_force, (3,), n))
        object.__setattr__(self, "angular_rate",
                           _as_array("angular_rate", self.angular_rate, (3,), n))
        for opt in ("angular_accel", "attitude"):
            v = getattr(self, opt)
            if v is not None:
                object.__setattr__(self, opt, _as_array(opt, v, (3,), n))
        if self.attitude is not None:          # angles are periodic: the principal range
            att = principal_euler(self.attitude)
            if att is not self.attitude:
                att.flags.writeable = False
                object.__setattr__(self, "attitude", att)
        where = f"scenario {self.name!r}"
        object.__setattr__(self, "params", _freeze_params(self.params, where))
        limits = limits_of(self.params, where)
        try:
            check_plausible(self.t, self.specific_force, self.angular_rate, self.angular_accel,
                            self.attitude, limits)
        except ImplausibleScenario as exc:
            raise with_prefix(exc, where) from None

    # -- basic properties --------------------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        """Sample period [s] (the grid is uniform)."""
        return float(self.t[-1] / (self.n - 1))

    @property
    def duration_s(self) -> float:
        """Duration [s] (time of the last sample; the first is at 0)."""
        return float(self.t[-1])

    def summary(self) -> dict[str, Any]:
        """Peak values and basics, JSON-compatible.

        ``peak_specific_force_dev_m_s2``: largest |f - (0, 0, -g)| per axis [m/s², body axes],
        i.e. the departure from 1 g level flight; ``peak_rate_deg_s``: largest |p|, |q|, |r|
        [deg/s].
        """
        dev = self.specific_force - np.array([0.0, 0.0, -G0])
        return {
            "name": self.name, "family": self.family, "source": self.source,
            "duration_s": round(self.duration_s, 6), "dt_s": round(self.dt, 9),
            "samples": self.n,
            "peak_specific_force_dev_m_s2": [round(float(v), 4)
                                             for v in np.max(np.abs(dev), axis=0)],
            "peak_rate_deg_s": [round(float(v), 4)
                                for v in np.degrees(np.max(np.abs(self.angular_rate), axis=0))],
            "has_angular_accel": self.angular_accel is not None,
            "has_attitude": self.attitude is not None,
        }

    # -- identity ------------------------------------------------------------------------------

    def digest(self) -> str:
        """SHA-256 over the name, family, source, params and the exact bytes of every array."""
        h = hashlib.sha256()
        h.update(json.dumps([self.name, self.family, self.source, dict(self.params)],
                            sort_keys=True).encode())
        for key in ("t", "specific_force", "angular_rate", "angular_accel", "attitude"):
            v = getattr(self, key)
            h.update(key.encode())
            if v is None:
                h.update(b"<none>")
            else:
                h.update(np.ascontiguousarray(v, dtype="<f8").tobytes())
        return h.hexdigest()

    def identical(self, other: Scenario) -> bool:
        """True when ``other`` is the same scenario bit for bit (arrays, metadata, params)."""
        return self.digest() == other.digest()

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validated again)."""
        kw = {k: getattr(self, k) for k in ("name", "family", "source", "t", "specific_force",
                                             "angular_rate", "angular_accel", "attitude")}
        kw["params"] = dict(self.params)
        kw.update(changes)
        return Scenario(**kw)

    # -- resampling ----------------------------------------------------------------------------

    def resample(self, dt: float) -> Scenario:
        """The scenario on a uniform grid of period ``dt`` [s] from 0 to at most the last
        sample, by linear interpolation of every channel but the attitude, which is
        interpolated as a rotation (:func:`~.attitude.interpolate_euler`: no jump at a wrap)."""
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0.0):
            raise ScenarioError(f"resample: dt must be a positive number of seconds, got "
                                f"{quote(dt)}")
        if dt == self.dt:
            return self
        m = int(np.floor(self.duration_s / dt * (1.0 + 1e-12))) + 1
        check_samples(m, f"resample: scenario {quote(self.name)} ({number(self.duration_s)} s) "
                         f"at dt = {number(dt)} s would have", ScenarioError)
        if m < 2:
            raise ScenarioError(f"resample: dt = {dt} s is longer than scenario "
                                f"{self.name!r} ({self.duration_s} s)")
        t_new = np.arange(m, dtype=np.float64) * dt

        def interp(a: Array | None) -> Array | None:
            if a is None:
                return None
            return np.stack([np.interp(t_new, self.t, a[:, j]) for j in range(a.shape[1])],
                            axis=1)

        return Scenario(self.name, self.family, self.source, t_new,
                        interp(self.specific_force), interp(self.angular_rate),  # type: ignore[arg-type]
                        interp(self.angular_accel),
                        None if self.attitude is None else
                        interpolate_euler(t_new, self.t, self.attitude), dict(self.params))

    # -- files -----------------------------------------------------------------------------------

    def to_npz(self, path: str | Path, *, replace: bool = True) -> Path:
        """Write the scenario to ``path`` (NPZ, atomically: temp file + rename). The metadata
        (JSON) holds name, family, source, params and the :meth:`digest`, checked on load.
        ``replace=False``: never over an existing file, also one that appeared meanwhile
        (:class:`FileExistsError`; :func:`~washout_gym.envs.util.io.atomic_path`)."""
        meta = {"format": NPZ_FORMAT, "name": self.name, "family": self.family,
                "source": self.source, "params": dict(self.params), "digest": self.digest()}
        arrays: dict[str, Any] = {"t": self.t, "specific_force": self.specific_force,
                                  "angular_rate": self.angular_rate,
                                  "meta": np.array(json.dumps(meta, sort_keys=True))}
        for opt in ("angular_accel", "attitude"):
            v = getattr(self, opt)
            if v is not None:
                arrays[opt] = v
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        return atomic_write_bytes(Path(path), buf.getvalue(), replace=replace)

    @classmethod
    def from_npz(cls, path: str | Path) -> Scenario:
        """Read a file written by :meth:`to_npz`; a damaged, altered, oversized or foreign
        file raises :class:`ScenarioError` (members are checked by name, type and declared
        size before they are read; the digest is verified)."""
        p = Path(path)
        allowed = npy_member_names(lambda n: None if n in NPZ_MEMBERS else
                                   f"a scenario NPZ holds only {list(NPZ_MEMBERS)}")
        with open_archive(p, "scenario NPZ", ScenarioError, allowed) as zf:
            members = {n[:-4] for n in zf.namelist()}
            if "meta" not in members:
                raise ScenarioError(f"{p}: not a washout-gym scenario NPZ (no 'meta' entry; for "
                                    f"a recording use `washout-gym scenarios import`)")
            lim = current_limits()
            if zf.getinfo("meta.npy").file_size > lim.config_bytes:
                raise ScenarioError(f"{p}: the 'meta' entry is larger than the "
                                    f"{lim.config_bytes} bytes allowed")
            for k in members - {"meta"}:  # at most `samples` rows of 3 float64 each
                size = zf.getinfo(f"{k}.npy").file_size
                if size > lim.samples * 24 + 4096:
                    raise ScenarioError(f"{p}: entry {k!r} declares {size} bytes, more than "
                                        f"{lim.samples} samples (limit 'samples' of "
                                        f"washout_gym.envs.util.reading)")
            meta_arr = read_npy(zf, "meta.npy", str(p), ScenarioError, kinds="U")
            data = {k: read_npy(zf, f"{k}.npy", str(p), ScenarioError, kinds="f")
                    for k in members if k != "meta"}
        meta = parse_json(str(meta_arr.reshape(()).item()) if meta_arr.size == 1 else "",
                          f"{p}: entry 'meta'", ScenarioError)
        if not isinstance(meta, dict) or meta.get("format") != NPZ_FORMAT:
            fmt = meta.get("format") if isinstance(meta, dict) else None
            raise ScenarioError(f"{p}: unknown scenario format {quote(fmt)}, expected "
                                f"{NPZ_FORMAT!r}")
        try:
            sc = cls(meta["name"], meta["family"], meta["source"], data["t"],
                     data["specific_force"], data["angular_rate"], data.get("angular_accel"),
                     data.get("attitude"), meta["params"])
        except KeyError as exc:
            raise ScenarioError(f"{p}: scenario NPZ lacks entry {exc}") from None
        except ScenarioError as exc:
            raise with_prefix(exc, str(p)) from None
        if sc.digest() != meta.get("digest"):
            raise ScenarioError(f"{p}: digest mismatch, the file is damaged or was altered")
        return sc

    def to_csv(self, path: str | Path, *, digits: int = 17, replace: bool = True) -> Path:
        """Write the scenario in the recording format (``docs/recordings.md``), atomically:
        ``#`` header lines with name, family, source and params, then the SI columns
        :data:`SI_COLUMNS` (the optional groups when present). ``digits`` significant digits
        (17: exact; read it back with
        :func:`~washout_gym.envs.scenarios.recordings.read_recording`). ``replace=False``:
        never over an existing file, as :meth:`to_npz`."""
        names, data = self.si_columns()
        out = [
            "# washout-gym aircraft-motion recording (format: docs/recordings.md)",
            "# specific force at the pilot station, body axes x fwd y right z down, gravity "
            "included",
            f"# name: {self.name}",
            f"# family: {self.family}",
            f"# source: {self.source}",
            f"# params: {json.dumps(dict(self.params), sort_keys=True)}",
            ",".join(names),
        ]
        fmt = f"%.{digits}g"
        out.extend(",".join(fmt % v for v in row) for row in data)
        return atomic_write_bytes(Path(path), ("\n".join(out) + "\n").encode("utf-8"),
                                  replace=replace)

    def si_columns(self) -> tuple[list[str], np.ndarray]:
        """The recording-format SI column names and the ``(N, C)`` data of this scenario."""
        names = list(SI_COLUMNS["required"])
        parts = [self.t[:, None], self.specific_force, self.angular_rate]
        for group in ("angular_accel", "attitude"):
            v = getattr(self, group)
            if v is not None:
                names += SI_COLUMNS[group]
                parts.append(v)
        return names, np.concatenate(parts, axis=1)


NPZ_MEMBERS: tuple[str, ...] = ("meta", "t", "specific_force", "angular_rate", "angular_accel",
                                "attitude")
"""The entries of a scenario NPZ file."""

SI_COLUMNS: dict[str, tuple[str, ...]] = {
    "required": ("t_s", "fx_m_s2", "fy_m_s2", "fz_m_s2", "p_rad_s", "q_rad_s", "r_rad_s"),
    "angular_accel": ("pdot_rad_s2", "qdot_rad_s2", "rdot_rad_s2"),
    "attitude": ("phi_rad", "theta_rad", "psi_rad"),
}
"""The recording-format columns a scenario is written with (SI units)."""
