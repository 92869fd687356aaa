"""Plausibility of aircraft motion: the one validation every scenario passes, however it enters
(constructed in code, read from a CSV or column NPZ recording, from a scenario NPZ, from the
cache).

A :class:`~washout_gym.envs.scenarios.record.Scenario` checks its structure itself (shapes,
finite values, a uniform time grid from 0); :func:`check_plausible` then checks that the
numbers are aircraft motion at the pilot station in SI units, body axes x forward, y right,
z down, gravity included. The limits catch the usual unit and frame mistakes:

=============================  ==========================  =====================================
check                          default                     catches
=============================  ==========================  =====================================
``dt_s``                       sample period in            ms labelled ``s`` (dt 10 s), s
                               [0.0002, 0.5] s             labelled ``ms`` (dt 1e-5 s)
``duration_s``                 at most 86400 s             ms labelled ``s``
``peak_specific_force_g``      |f| per axis <= 10 g        g or ft/s² labelled ``m_s2`` peaks
``median_specific_force_g``    median |f| in [0.5, 2.5] g  ft/s² labelled ``m_s2`` (3.3 g all
                                                           the time), gravity removed (~0 g)
``mean_fz_g``                  mean fz <= -0.5 g           z up (+1 g), gravity removed
``peak_rate_rad_s``            |p|, |q|, |r| <= 10 rad/s   deg/s labelled ``rad_s``
``rms_rate_rad_s``             RMS |omega| <= 1 rad/s      deg/s labelled ``rad_s`` (moderate)
``peak_angular_accel_rad_s2``  <= 100 rad/s²               deg/s² labelled ``rad_s2``
``attitude_consistency``       0.5                         attitude and body rates that do not
                                                           agree (one of them in degrees)
``accel_consistency``          0.5                         angular accelerations that are not
                                                           the rates' derivative
``gap_s``                      0.5 s                       a recording's time base missing
                                                           more than 0.5 s at once (shorter
                                                           gaps and jitter are resampled,
                                                           :mod:`.recordings`)
=============================  ==========================  =====================================

The consistency checks compare, over 0.5 s windows, the change of the rates with the integral
of the angular accelerations, and the change of the attitude, as a rotation vector in body
axes (:func:`~washout_gym.envs.scenarios.attitude.window_rotations`: angles are periodic, so a
heading through north, a full roll or a loop through theta = +-90 deg is no change of its own),
with the integral of the body rates (windows shortened so that no change nears pi at the peak
rate); the value is the largest relative RMS mismatch allowed. Angles need no range check:
every scenario holds its attitude in the principal range
(:func:`~washout_gym.envs.scenarios.attitude.principal_euler`), any real angle wrapped to it.

A real flight outside a default (a sustained 6 g turn, an inverted pass, a spin) is allowed
*explicitly*, and the allowance travels with the scenario in its ``params``: ``params =
{"plausibility": {"median_specific_force_g": [0.5, 7.0]}}`` (or ``read_recording(path,
plausibility={...})``, or ``# params: {"plausibility": {...}}`` in a CSV). An allowance is a
number > 0 (``mean_fz_g``: any number) or, for ``dt_s`` and ``median_specific_force_g``, a
pair [low, high] with 0 <= low <= high, high > 0; a negative or reversed one is an error.
Every error names the check, the value found and the limit. An allowance widens a
plausibility check only, never a resource limit
(:class:`~washout_gym.envs.util.reading.ReadLimits`: a recording allowed a 10^6 s duration
still cannot be resampled to more than ``samples`` samples); those stay the user's, through
``$WASHOUT_GYM_LIMITS`` or ``read_limits``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.scenarios.attitude import window_rotations
from washout_gym.envs.util.errors import ScenarioError
from washout_gym.envs.util.text import number, quote
from washout_gym.envs.util.units import G0

Array = NDArray[np.float64]

PARAMS_KEY = "plausibility"
"""Key of a scenario's ``params`` holding its explicit allowances."""

WINDOW_S = 0.5
"""Window of the consistency checks [s]."""

ATTITUDE_WINDOW_RAD = 1.5
"""Largest attitude change [rad] a window of the attitude check may span at the peak body rate
(the window is shortened below :data:`WINDOW_S` for fast rotation, so that no change nears pi,
where a rotation vector is ambiguous)."""


@dataclass(frozen=True)
class Plausibility:
    """The limits of :func:`check_plausible` (see the module docstring), SI unless a name
    says g."""

    dt_s: tuple[float, float] = (2e-4, 0.5)
    duration_s: float = 86400.0
    peak_specific_force_g: float = 10.0
    median_specific_force_g: tuple[float, float] = (0.5, 2.5)
    mean_fz_g: float = -0.5
    peak_rate_rad_s: float = 10.0
    rms_rate_rad_s: float = 1.0
    peak_angular_accel_rad_s2: float = 100.0
    attitude_consistency: float = 0.5
    accel_consistency: float = 0.5
    gap_s: float = 0.5

    def with_allowances(self, allowances: Any, where: str) -> Plausibility:
        """These limits with ``allowances`` (a mapping of check name to a number, or to a
        [low, high] pair for the range checks; :data:`SIGNED_LIMITS` says which values are
        allowed) applied; anything else is a ScenarioError naming ``where``, the check, the
        value and what is allowed."""
        if allowances is None:
            return self
        if not isinstance(allowances, Mapping):
            raise ScenarioError(f"{where}: params[{PARAMS_KEY!r}] must be a mapping of check "
                                f"names to limits, got {quote(allowances)}")
        names = {f.name: f for f in fields(self)}
        changes: dict[str, Any] = {}
        for key, value in allowances.items():
            if key not in names:
                raise ScenarioError(f"{where}: params[{PARAMS_KEY!r}]: unknown check "
                                    f"{quote(key)}; allowed: {sorted(names)}")
            default = getattr(self, key)
            pair = isinstance(default, tuple)
            signed = key in SIGNED_LIMITS
            ok = _is_pair(value) if pair else _is_number(value) and (signed or value > 0)
            if not ok:
                want = ("a [low, high] pair of numbers with 0 <= low <= high and high > 0"
                        if pair else "a finite number" if signed else "a finite number > 0")
                shown = f"[{number(default[0])}, {number(default[1])}]" if pair else \
                    number(default)
                raise ScenarioError(f"{where}: params[{PARAMS_KEY!r}][{key!r}]: value "
                                    f"{quote(value)} is not allowed; expected {want} (the "
                                    f"default is {shown})")
            changes[key] = (float(value[0]), float(value[1])) if pair else float(value)
        return replace(self, **changes)


SIGNED_LIMITS = frozenset({"mean_fz_g"})
"""The checks whose limit is a signed value (mean f_z [g], -0.5 by default, above 0 for
inverted flight): any finite number. Every other limit bounds a size (a sample period, a
duration, a magnitude, an RMS, a relative mismatch, a gap), so it must be > 0, and a range
[low, high] must have 0 <= low <= high, high > 0: a negative limit of a size, or a reversed
range, refuses every flight or means nothing."""


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_pair(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and len(v) == 2 and all(_is_number(x) for x in v) \
        and 0 <= v[0] <= v[1] and v[1] > 0


DEFAULT = Plausibility()


class ImplausibleScenario(ScenarioError):
    """A scenario's numbers fail a plausibility check. ``check`` names it; ``field``, ``axis``
    and ``sample`` locate the value when it is one value (None otherwise), so a recording's
    reader can name the file's line and column."""

    def __init__(self, message: str, check: str = "", field: str | None = None,
                 axis: int | None = None, sample: int | None = None) -> None:
        super().__init__(message)
        self.check = check
        self.field = field
        self.axis = axis
        self.sample = sample


def with_prefix(exc: ScenarioError, prefix: str) -> ScenarioError:
    """``exc`` again, its message prefixed (``"<file>: ..."``), its details kept."""
    if isinstance(exc, ImplausibleScenario):
        return ImplausibleScenario(f"{prefix}: {exc}", exc.check, exc.field, exc.axis,
                                   exc.sample)
    return ScenarioError(f"{prefix}: {exc}")


def _allow_hint(check: str) -> str:
    return (f"if the flight really is so, allow it explicitly with params "
            f"{{{PARAMS_KEY!r}: {{{check!r}: ...}}}}")


def check_plausible(t: Array, f: Array, w: Array, wdot: Array | None, att: Array | None,
                    limits: Plausibility = DEFAULT) -> None:
    """Raise :class:`ImplausibleScenario` for the first failed check (module docstring).

    t [s] (uniform, from 0), f [m/s², body axes, gravity included], w [rad/s], wdot [rad/s²]
    or None, att (phi, theta, psi) [rad] or None (any range: compared as rotations)."""
    dt = check_time(t, limits)
    _peak(f, limits.peak_specific_force_g * G0, "specific_force", "peak_specific_force_g",
          "m/s²", "specific force in g or ft/s² labelled m_s2?")
    norm = np.linalg.norm(f, axis=1)
    med = float(np.median(norm)) / G0
    lo, hi = limits.median_specific_force_g
    if not lo <= med <= hi:
        why = "specific force in ft/s² labelled m_s2?" if med > hi else \
            "gravity removed, or specific force in g labelled m_s2?"
        raise ImplausibleScenario(
            f"median |specific force| is {number(med)} g, outside [{number(lo)}, {number(hi)}] "
            f"g (check 'median_specific_force_g': a pilot spends most of a flight near 1 g; "
            f"{why}); {_allow_hint('median_specific_force_g')}", "median_specific_force_g",
            "specific_force")
    mean_fz = float(np.mean(f[:, 2])) / G0
    if mean_fz > limits.mean_fz_g:
        raise ImplausibleScenario(
            f"mean fz is {number(mean_fz)} g, above {number(limits.mean_fz_g)} g (check "
            f"'mean_fz_g': specific force must include gravity in z-down body axes, level "
            f"flight gives fz = -1 g = -9.81 m/s²; a z-up or gravity-free recording?); convert "
            f"it first, or {_allow_hint('mean_fz_g')}", "mean_fz_g", "specific_force", 2)
    _peak(w, limits.peak_rate_rad_s, "angular_rate", "peak_rate_rad_s", "rad/s",
          "rates in deg/s labelled rad_s?")
    rms = float(np.sqrt(np.mean(np.sum(w * w, axis=1))))
    if rms > limits.rms_rate_rad_s:
        raise ImplausibleScenario(
            f"RMS body rate is {number(rms)} rad/s ({number(math.degrees(rms))} deg/s), more "
            f"than {number(limits.rms_rate_rad_s)} rad/s (check 'rms_rate_rad_s': rates in "
            f"deg/s labelled rad_s?); {_allow_hint('rms_rate_rad_s')}", "rms_rate_rad_s",
            "angular_rate")
    if wdot is not None:
        _peak(wdot, limits.peak_angular_accel_rad_s2, "angular_accel",
              "peak_angular_accel_rad_s2", "rad/s²", "deg/s² labelled rad_s2?")
        _consistent(w, wdot, dt, limits.accel_consistency, "accel_consistency",
                    "angular_accel",
                    "the angular accelerations are not the derivative of the body rates "
                    "(one of them in degrees?)")
    if att is not None:
        # the attitude's change over each window as a rotation (no wrap, no gimbal lock)
        # against the body rates' integral; windows short enough that no change nears pi
        peak = float(np.max(np.abs(w), initial=0.0))
        k = max(1, min(int(round(WINDOW_S / dt)), int(ATTITUDE_WINDOW_RAD / max(peak * dt,
                                                                                  1e-12))))
        if att.shape[0] > k:
            _compare_windows(window_rotations(att, k), _window_integrals(w, dt, k),
                             limits.attitude_consistency, "attitude_consistency", "attitude",
                             k * dt, "the attitude does not follow from the body rates "
                             "(angles or rates in degrees labelled rad?)")


def check_time(t: Array, limits: Plausibility = DEFAULT) -> float:
    """The sample period [s] of the time axis ``t`` (uniform, from 0) if it and the duration
    are plausible, else :class:`ImplausibleScenario` (checks ``dt_s``, ``duration_s``)."""
    n = t.shape[0]
    dt = float((t[-1] - t[0]) / (n - 1))
    lo, hi = limits.dt_s
    if not lo <= dt <= hi:
        raise ImplausibleScenario(
            f"sample period {number(dt)} s is outside [{number(lo)}, {number(hi)}] s (check "
            f"'dt_s': time in ms labelled s, or s labelled ms?); {_allow_hint('dt_s')}", "dt_s")
    if t[-1] - t[0] > limits.duration_s:
        raise ImplausibleScenario(
            f"duration {number(t[-1] - t[0])} s is more than {number(limits.duration_s)} s "
            f"(check 'duration_s': time in ms labelled s?); {_allow_hint('duration_s')}",
            "duration_s")
    return dt


def _peak(a: Array, cap: float, field: str, check: str, unit: str, why: str) -> None:
    over = np.flatnonzero((np.abs(a) > cap).any(axis=1))
    if over.size:
        i = int(over[0])
        axis = int(np.argmax(np.abs(a[i])))
        raise ImplausibleScenario(
            f"{field}[{axis}] = {number(a[i, axis])} {unit} at sample {i} is beyond "
            f"+-{number(cap)} {unit} (check {check!r}: {why}); {_allow_hint(check)}",
            check, field, axis, i)


def _window_integrals(xdot: Array, dt: float, k: int) -> Array:
    """``(N - k, C)`` trapezoidal integrals of ``xdot`` over the windows [i, i + k]."""
    cum = np.concatenate([np.zeros((1, xdot.shape[1])),
                          np.cumsum(0.5 * (xdot[1:] + xdot[:-1]) * dt, axis=0)])
    return cum[k:] - cum[:-k]


def _consistent(x: Array, xdot: Array, dt: float, tolerance: float, check: str, field: str,
                what: str) -> None:
    """Change of ``x`` over 0.5 s windows against the integral of ``xdot``."""
    k = max(1, int(round(WINDOW_S / dt)))
    if x.shape[0] <= k:
        return
    _compare_windows(x[k:] - x[:-k], _window_integrals(xdot, dt, k), tolerance, check, field,
                     k * dt, what)


def _compare_windows(d_x: Array, d_int: Array, tolerance: float, check: str, field: str,
                     window_s: float, what: str) -> None:
    """Relative RMS mismatch of the windows' changes ``d_x`` and integrals ``d_int``."""
    scale = max(float(np.sqrt(np.mean(d_x ** 2))), float(np.sqrt(np.mean(d_int ** 2))))
    if scale < 1e-3:  # (almost) no motion: nothing to compare
        return
    err = float(np.sqrt(np.mean((d_x - d_int) ** 2))) / scale
    if err > tolerance:
        raise ImplausibleScenario(
            f"{what}: relative mismatch {number(err)} over {number(window_s)} s windows, more "
            f"than {number(tolerance)} (check {check!r}); {_allow_hint(check)}", check, field)


def limits_of(params: Mapping[str, Any], where: str) -> Plausibility:
    """The limits for a scenario with ``params`` (its explicit allowances applied)."""
    return DEFAULT.with_allowances(params.get(PARAMS_KEY), where)
