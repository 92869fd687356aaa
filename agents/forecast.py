"""A learned forecast of the aircraft cue, for the causal model-predictive drive (docs/physics.md
§9.8).

The causal ``mpc`` (:mod:`washout_gym.agents.mpc`) knows the aircraft cue up to the present
sample and must guess the rest of its horizon; a held or decaying present sample is the guess
of ``prediction: hold`` / ``decay``. :class:`CueForecaster` is a guess learned from flights: a
linear map, fitted offline by ridge regression on the training split's scenarios
(``washout-gym fit-forecast``, :mod:`washout_gym.train.tuning.forecast`), from the cue's recent
past to its next seconds.

**The cue** w is the six channels the MPC plans against: ``f + g e_z`` [m/s², aircraft body
axes at the pilot station, z down; 0 when upright and unaccelerated] and the body rate ω
[rad/s]. Each channel is divided by its ``scale`` (the standard deviation of that channel over
the training samples) before the map, and multiplied back after it.

**Inputs** (causal): the K = ``lags`` samples ``w(k), w(k - m), ..., w(k - (K-1) m)`` at the
present sim step k, every m = ``lag_steps`` sim steps back (a sample before the flight's start
is its first sample), then a constant 1: ``6 K + 1`` numbers.

**Outputs**: the change from the present sample at H = ``knots`` knots ahead, every
``knot_steps`` sim steps: ``w(k + (h+1) n) - w(k)``, h = 0 .. H-1, ``6 H`` numbers. Between the
present and the knots the forecast is linear interpolation, after the last knot it is held. A
forecaster with all weights 0 is therefore ``prediction: hold``; ridge regression shrinks
toward it.

File format (JSON, data only; nothing in it runs as code)::

    {"format": "washout-gym/forecaster", "name": ..., "dt": 0.01,     # the sim step [s]
     "lags": K, "lag_steps": m, "knots": H, "knot_steps": n,
     "scale": [6 numbers],                     # per channel: m/s² (3), rad/s (3)
     "weight": [[6H numbers] x (6K + 1)],      # rows: lag-major inputs (lag 0 = present), 1
     "fit": {...}}                             # the fit's settings, scenarios and scores
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.util.errors import CheckpointError, ConfigError

Array = NDArray[np.float64]

FORECASTER_FORMAT = "washout-gym/forecaster"
"""The ``format`` of a forecaster file."""


@dataclass(frozen=True, eq=False)
class CueForecaster:
    """The linear cue forecast of the module docstring.

    Args:
        dt: the sim step the lags and knots count in [s].
        lags: K, past samples read (the present included). lag_steps: sim steps between them.
        knots: H, forecast knots. knot_steps: sim steps between them (the first is
            ``knot_steps`` ahead).
        scale: ``(6,)`` per-channel normalisation [m/s² (3), rad/s (3)], positive.
        weight: ``(6 K + 1, 6 H)`` the map, normalised inputs to normalised changes.
        fit: the fit's record (provenance; not read by the forecast).
        name: a label.
    """

    dt: float
    lags: int
    lag_steps: int
    knots: int
    knot_steps: int
    scale: Array
    weight: Array
    fit: dict[str, Any] = field(default_factory=dict)
    name: str = "forecaster"

    def __post_init__(self) -> None:
        where = f"forecaster {self.name!r}"
        for key in ("lags", "lag_steps", "knots", "knot_steps"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise CheckpointError(f"{where}: {key} must be a positive integer, got {v!r}")
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise CheckpointError(f"{where}: dt must be a positive number of seconds, got "
                                  f"{self.dt!r}")
        scale = np.array(self.scale, dtype=np.float64)
        if scale.shape != (6,) or not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            raise CheckpointError(f"{where}: scale must be 6 positive finite numbers (m/s² x 3, "
                                  f"rad/s x 3), got shape {scale.shape}")
        weight = np.array(self.weight, dtype=np.float64)
        shape = (6 * self.lags + 1, 6 * self.knots)
        if weight.shape != shape:
            raise CheckpointError(f"{where}: weight must be {shape[0]} x {shape[1]} (6 lags + 1 "
                                  f"rows, 6 knots columns), got {weight.shape}")
        if not np.all(np.isfinite(weight)):
            raise CheckpointError(f"{where}: weight holds non-finite values")
        for a in (scale, weight):
            a.flags.writeable = False
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "weight", weight)

    @property
    def reach_steps(self) -> int:
        """Sim steps from the present to the last knot."""
        return self.knots * self.knot_steps

    @property
    def history_steps(self) -> int:
        """Sim steps from the oldest sample read to the present."""
        return (self.lags - 1) * self.lag_steps

    # -- the forecast ---------------------------------------------------------------------------
    def features(self, past: Array) -> Array:
        """``(..., 6 K + 1)`` the normalised inputs of ``past`` ``(..., K, 6)`` (lag 0 first:
        the present), the constant 1 last."""
        x = np.asarray(past, dtype=np.float64) / self.scale
        flat = x.reshape(*x.shape[:-2], 6 * self.lags)
        return np.concatenate([flat, np.ones((*flat.shape[:-1], 1))], axis=-1)

    def knot_values(self, past: Array) -> Array:
        """``(..., H, 6)`` the cue forecast at the knots [SI] from ``past`` ``(..., K, 6)``."""
        past = np.asarray(past, dtype=np.float64)
        change = (self.features(past) @ self.weight).reshape(*past.shape[:-2], self.knots, 6)
        return past[..., 0:1, :] + change * self.scale

    def history(self, cue: Array, k: int) -> Array:
        """``(K, 6)`` the samples the forecast at sim step ``k`` reads from ``cue`` ``(n, 6)``
        (rows 0 .. k only; before row 0 the first row)."""
        rows = np.maximum(k - self.lag_steps * np.arange(self.lags), 0)
        return np.asarray(cue[rows], dtype=np.float64)

    def path(self, past: Array, n: int, knots: Array | None = None) -> Array:
        """``(n, 6)`` the cue over the next ``n`` sim steps (the present's row first, as the
        MPC's horizon reads it): linear from the present sample through the knots (this
        forecaster's, or ``knots`` ``(H, 6)``), held after the last."""
        past = np.asarray(past, dtype=np.float64)
        knots = self.knot_values(past) if knots is None else np.asarray(knots)
        t_knots = np.concatenate([[0.0], self.knot_steps * (np.arange(self.knots) + 1.0)])
        values = np.concatenate([past[0:1], knots], axis=0)
        t = np.arange(n, dtype=np.float64)
        return np.stack([np.interp(t, t_knots, values[:, c]) for c in range(6)], axis=1)

    # -- files ----------------------------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        """The file's content (module docstring)."""
        return {"format": FORECASTER_FORMAT, "name": self.name, "dt": float(self.dt),
                "lags": int(self.lags), "lag_steps": int(self.lag_steps),
                "knots": int(self.knots), "knot_steps": int(self.knot_steps),
                "scale": [float(v) for v in self.scale],
                "weight": [[float(v) for v in row] for row in self.weight],
                "fit": self.fit}

    def save(self, path: str | Path) -> Path:
        """Write the forecaster as JSON (atomically); returns the path."""
        import json

        from washout_gym.envs.util.io import atomic_write_text

        return atomic_write_text(path, json.dumps(self.to_json(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> CueForecaster:
        """Read a forecaster file; a :class:`CheckpointError` naming the path and what is
        wrong for a missing, unreadable or malformed one."""
        from washout_gym.agents.base import require_file
        from washout_gym.envs.util.reading import read_json

        p = require_file(path, "forecaster file")
        try:
            data = read_json(p, "forecaster file", CheckpointError)
        except CheckpointError as exc:
            raise CheckpointError(f"forecaster file {str(p)!r} is unreadable: {exc}") from None
        if not isinstance(data, dict) or data.get("format") != FORECASTER_FORMAT:
            got = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise CheckpointError(f"{str(p)!r} is not a forecaster file (format {got!r}; "
                                  f"expected {FORECASTER_FORMAT!r}, written by `washout-gym "
                                  f"fit-forecast`)")
        keys = ("dt", "lags", "lag_steps", "knots", "knot_steps", "scale", "weight")
        missing = [k for k in keys if k not in data]
        unknown = sorted(set(data) - {*keys, "format", "name", "fit"})
        if missing or unknown:
            raise CheckpointError(f"forecaster file {str(p)!r}: missing keys {missing}, "
                                  f"unknown keys {unknown}; allowed: {list(keys)} + name, fit")
        fit = data.get("fit", {})
        if not isinstance(fit, dict):
            raise CheckpointError(f"forecaster file {str(p)!r}: 'fit' must be a mapping")
        try:
            return cls(dt=data["dt"], lags=data["lags"], lag_steps=data["lag_steps"],
                       knots=data["knots"], knot_steps=data["knot_steps"],
                       scale=np.asarray(data["scale"], dtype=np.float64),
                       weight=np.asarray(data["weight"], dtype=np.float64), fit=fit,
                       name=str(data.get("name", p.stem)))
        except (TypeError, ValueError) as exc:
            raise CheckpointError(f"forecaster file {str(p)!r}: {exc}") from None
        except CheckpointError as exc:
            raise CheckpointError(f"{str(p)!r}: {exc}") from None


@dataclass(frozen=True)
class AdaptiveSettings:
    """The online part of ``prediction: adaptive`` (:func:`adaptive_knots`; SI).

    ar_order: p, the order of the autoregressive model fitted to the flight's own past.
    ar_window_s: how much of that past it is fitted on [s]. ar_ridge: its ridge weight [-, per
    sample, on normalised values]. combine_window_s: how far back the experts' forecasts are
    scored [s]. decay_time_s: the decay expert's time constant [s].
    """

    ar_order: int = 8
    ar_window_s: float = 20.0
    ar_ridge: float = 1e-3
    combine_window_s: float = 3.0
    decay_time_s: float = 3.0

    def __post_init__(self) -> None:
        if isinstance(self.ar_order, bool) or not isinstance(self.ar_order, int) or \
                self.ar_order < 1:
            raise ConfigError(f"adaptive forecast: ar_order must be a positive integer, got "
                              f"{self.ar_order!r}")
        for key in ("ar_window_s", "ar_ridge", "combine_window_s", "decay_time_s"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"adaptive forecast: {key} must be a positive number, got "
                                  f"{v!r} (ar_ridge 0 leaves a flight at rest singular)")


ADAPTIVE_EXPERTS = ("learned", "ar", "decay")
"""The experts ``prediction: adaptive`` combines: the offline forecaster, the flight's own
autoregressive model, and the present sample decaying."""


def _ar_fit(x: Array, p: int, ridge: float) -> Array | None:
    """``(6, p + 1)`` per-channel AR coefficients (lags 1..p, then a constant) of the normalised
    series ``x`` ``(T, 6)`` (oldest first), by ridge least squares; None when too short."""
    T = len(x)
    if T < 3 * (p + 1):
        return None
    rows = np.arange(p, T)
    X = np.stack([x[rows - j] for j in range(1, p + 1)] + [np.ones((len(rows), 6))],
                 axis=-1)                                   # (N, 6, p + 1)
    y = x[rows]                                             # (N, 6)
    A = np.einsum("nci,ncj->cij", X, X)
    A[:, np.arange(p), np.arange(p)] += ridge * len(rows)
    b = np.einsum("nci,nc->ci", X, y)
    return np.asarray(np.linalg.solve(A, b[..., None])[..., 0], dtype=np.float64)


def _ar_iterate(coef: Array, recent: Array, steps: int) -> Array:
    """``(M, steps, 6)``: each of M starts ``recent`` ``(M, p, 6)`` (newest last) run ahead
    ``steps`` decimated samples by the per-channel AR model ``coef`` ``(6, p + 1)``."""
    p = coef.shape[1] - 1
    buf = np.array(recent, dtype=np.float64)
    out = np.empty((buf.shape[0], steps, 6))
    lag_w = coef[:, :p][:, ::-1].T                           # (p, 6): oldest .. newest
    for h in range(steps):
        nxt = np.einsum("mpc,pc->mc", buf[:, -p:], lag_w) + coef[:, p]
        out[:, h] = nxt
        buf = np.concatenate([buf[:, 1:], nxt[:, None]], axis=1)
    return out


def adaptive_reach(fc: CueForecaster, s: AdaptiveSettings) -> int:
    """Sim steps before the present that :func:`adaptive_knots` reads: the AR model's window
    and lags and the scored past's starts, or the learned forecasts' histories from those
    starts, whichever reaches further."""
    m = fc.knot_steps
    scored = int(round(s.combine_window_s / (m * fc.dt)))
    window = int(round(s.ar_window_s / (m * fc.dt)))
    return max(fc.history_steps + m * scored, m * (s.ar_order + 1 + scored + window))


def adaptive_knots(fc: CueForecaster, cue: Array, k: int, s: AdaptiveSettings) -> Array:
    """``(H, 6)`` the knots of ``prediction: adaptive`` at sim step ``k`` from ``cue`` rows
    ``0 .. k`` only (SI; docs/physics.md §9.8): per channel, the forecasts of the experts of
    :data:`ADAPTIVE_EXPERTS` weighted by the inverse of their mean square error on the knots
    that have come true among the forecasts they made over the last ``combine_window_s``
    (before any has, the learned forecaster alone; an AR model that is not yet fitted, or
    whose forecast from the present runs away, gets weight 0)."""
    m, H, p = fc.knot_steps, fc.knots, s.ar_order
    J = max(1, int(round(s.combine_window_s / (m * fc.dt))))
    W = max(1, int(round(s.ar_window_s / (m * fc.dt))))
    rows = k - m * np.arange(W + J + p + 1)[::-1]             # the knot grid, oldest first
    x = np.asarray(cue[rows[rows >= 0]], dtype=np.float64) / fc.scale       # (T, 6)
    T = len(x)
    S = min(J, T - 1) + 1                                     # starts: 0 .. S-1 decisions back
    starts = T - 1 - np.arange(S)
    past = np.stack([fc.history(cue, k - m * j) for j in range(S)])         # (S, K, 6)
    learned = fc.knot_values(past) / fc.scale                 # (S, H, 6)
    ar = np.zeros_like(learned)
    usable = np.zeros(6, dtype=bool)
    coef = _ar_fit(x[max(0, T - W):], p, s.ar_ridge)
    if coef is not None and starts[-1] - p + 1 >= 0:
        recent = np.stack([x[st - p + 1:st + 1] for st in starts])          # (S, p, 6)
        ar = _ar_iterate(coef, recent, H)
        bound = 3.0 * np.max(np.abs(x), axis=0) + 3.0
        usable = np.all(np.isfinite(ar[0]) & (np.abs(ar[0]) <= bound), axis=0)
        ar = np.nan_to_num(ar, nan=0.0, posinf=0.0, neginf=0.0)
    factor = np.exp(-m * fc.dt * (np.arange(H) + 1.0) / s.decay_time_s)
    decay = x[starts][:, None, :] * factor[None, :, None]
    F = np.stack([learned, ar, decay])                        # (3, S, H, 6)
    # knot h of the forecast made j decisions back has come true when h + 1 <= j
    js, hs = np.nonzero(np.arange(H)[None, :] < np.arange(S)[:, None])
    if js.size == 0:
        wts = np.zeros((3, 6))
        wts[0] = 1.0
    else:
        actual = x[starts[0] - (js - hs - 1)]                 # (P, 6)
        mse = np.mean((F[:, js, hs] - actual[None]) ** 2, axis=1)          # (3, 6)
        inv = 1.0 / (mse + 1e-9)
        inv[1, ~usable] = 0.0
        wts = inv / inv.sum(axis=0, keepdims=True)
    return np.einsum("ec,ehc->hc", wts, F[:, 0]) * fc.scale


__all__ = ["ADAPTIVE_EXPERTS", "FORECASTER_FORMAT", "AdaptiveSettings", "CueForecaster",
           "adaptive_knots", "adaptive_reach"]
