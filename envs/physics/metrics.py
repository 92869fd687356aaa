"""Cue-fidelity metrics (docs/physics.md §6), shared by the reward and the evaluation.

Six perceived-cue channels, in this order: specific force x, y, z [m/s², body axes, static 1 g
removed] and angular rate roll, pitch, yaw [rad/s, body axes]. Each error is normalised by its
perception threshold, so "1" means "just noticeable".

:class:`FidelityAccumulator` keeps running sums per batch member (no Python loop over members)
so that an interval (the reward) and an episode (the evaluation) are summarised by the same code.
A member's sums are one typed record, :data:`SUMS`; one member's update is the compiled
:func:`accumulate_1`, which the core's compiled interval calls every sim step.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.physics.jit import (
    A1,
    A2,
    M1,
    Record,
    c64,
    cbool,
    kernel,
    nan_min,
    records,
    struct,
)

CHANNELS: tuple[str, ...] = ("fx", "fy", "fz", "p", "q", "r")
"""Perceived-cue channels: fx, fy, fz [m/s²], p, q, r [rad/s], pilot body axes."""

Array = NDArray[np.float64]

N_SUMS = 8
"""Running sums per channel: e², [|e| > 1], x, y, x², y², xy, false cue (:func:`accumulate_1`)."""
N_COUNTS = 4
"""Running counts: steps, envelope hits, guard activations, stroke violations."""

SUMS = struct([("sums", np.float64, (N_SUMS, 6)), ("counts", np.float64, (N_COUNTS,)),
               ("min_margin", np.float64)])
"""One member's running sums (record type). sums, per channel: e², [|e| > 1], x, y, x², y², xy,
false cue (x = perceived aircraft cue, y = perceived sim cue, e = (y - x) / threshold). counts:
steps, envelope hits, guard activations, stroke violations. min_margin [m] (+inf: no step)."""

_SUMS = records(SUMS)


def new_sums(batch: int) -> np.ndarray:
    """Zeroed sums for ``batch`` members (minimum margin +inf)."""
    out = np.zeros(batch, dtype=SUMS)
    out["min_margin"] = np.inf
    return out


@kernel()
def accumulate_1(acc: Record, inv_thr: Array, thr: Array, x: Array, xc: int, y: Array,
                 yc: int, envelope_hit: bool, guard: bool, violation: bool,
                 margin: float) -> None:  # pragma: no cover - compiled
    """One sim step into one member's running sums (its :data:`SUMS` record), in place:
    perceived aircraft cue ``x[xc:xc + 6]``, perceived sim cue ``y[yc:yc + 6]``
    (:data:`CHANNELS`), the step's events and its smallest margin [m]; ``inv_thr``, ``thr``
    ``(6,)`` the thresholds."""
    s = acc.sums
    for c in range(6):
        xv, yv = x[xc + c], y[yc + c]
        e = (yv - xv) * inv_thr[c]
        s[0, c] += e * e
        s[1, c] += 1.0 if np.abs(e) > 1.0 else 0.0
        s[2, c] += xv
        s[3, c] += yv
        s[4, c] += xv * xv
        s[5, c] += yv * yv
        s[6, c] += xv * yv
        s[7, c] += 1.0 if (np.abs(yv) > thr[c] and yv * xv < 0.0) else 0.0
    n = acc.counts
    n[0] += 1.0
    n[1] += 1.0 if envelope_hit else 0.0
    n[2] += 1.0 if guard else 0.0
    n[3] += 1.0 if violation else 0.0
    if margin < acc.min_margin:
        acc.min_margin = margin


@kernel()
def merge_1(into: Record, other: Record) -> None:  # pragma: no cover - compiled
    """Add one member's sums ``other`` (an interval's) into ``into`` (an episode's)."""
    for k in range(N_SUMS):
        for c in range(6):
            into.sums[k, c] += other.sums[k, c]
    for k in range(N_COUNTS):
        into.counts[k] += other.counts[k]
    into.min_margin = nan_min(into.min_margin, other.min_margin)


@kernel()
def clear_1(acc: Record) -> None:  # pragma: no cover - compiled
    """Zero one member's sums (minimum margin +inf)."""
    for k in range(N_SUMS):
        for c in range(6):
            acc.sums[k, c] = 0.0
    for k in range(N_COUNTS):
        acc.counts[k] = 0.0
    acc.min_margin = np.inf


@kernel((_SUMS, A1, A1, A2, A2, M1, M1, M1, A1, M1))
def _accumulate_batch(acc: np.ndarray, inv_thr: Array, thr: Array, pa: Array, ps: Array,
                      envelope_hit: NDArray[np.bool_], guard: NDArray[np.bool_],
                      violation: NDArray[np.bool_], margin: Array,
                      active: NDArray[np.bool_]) -> None:  # pragma: no cover - compiled
    for b in range(pa.shape[0]):
        if active[b]:
            accumulate_1(acc[b], inv_thr, thr, pa[b], 0, ps[b], 0, envelope_hit[b], guard[b],
                         violation[b], margin[b])


@dataclass(frozen=True)
class FidelityMetrics:
    """Summary of an interval or episode, one entry per batch member (arrays of shape (B,) or
    (B, 6) over :data:`CHANNELS`).

    error_rms: per-channel RMS of (perceived sim - perceived aircraft) / threshold [-].
    perceived_error_rms: sqrt of the mean over the six channels of the squared normalised
        error [-]: the headline number.
    above_threshold: per-channel fraction of steps whose normalised error exceeds 1 [-].
    correlation: per-channel Pearson correlation of perceived sim vs aircraft cue [-]
        (0 where it is undefined because either signal is constant: a value, not NaN, so
        that infos and result rows compare equal between replays).
    false_cues: per-channel count of steps where the perceived sim cue is above threshold with
        the opposite sign of the perceived aircraft cue.
    envelope_hits, guard_activations, stroke_violations: counts of steps with at least one
        event (docs/physics.md §5, "what limit hit means").
    min_margin: minimum leg (or axis) margin over the interval [m]; negative = outside stroke.
    steps: number of sim steps summarised.
    """

    error_rms: Array
    perceived_error_rms: Array
    above_threshold: Array
    correlation: Array
    false_cues: Array
    envelope_hits: Array
    guard_activations: Array
    stroke_violations: Array
    min_margin: Array
    steps: Array

    def row(self, i: int = 0) -> dict[str, float]:
        """Flat, named scalars of batch member ``i`` (for CSV rows and ``info``)."""
        out: dict[str, float] = {}
        for key, val in asdict(self).items():
            v = np.asarray(val)[i]
            if np.ndim(v) == 0:
                out[key] = float(v)
            else:
                for ch, x in zip(CHANNELS, v):
                    out[f"{key}_{ch}"] = float(x)
        return out


def _per_member(a: Array, batch: int) -> Array:
    m = c64(a)
    return m if m.shape == (batch,) else np.broadcast_to(m, (batch,)).copy()


class FidelityAccumulator:
    """Running sums of the fidelity metrics for ``batch`` members.

    Args:
        batch: number of batch members B.
        thresholds: ``(6,)`` perception thresholds [m/s² x3, rad/s x3].

    Attributes:
        sums: the ``(B,)`` :data:`SUMS` records (updated in place by the compiled code).
    """

    def __init__(self, batch: int, thresholds: Array) -> None:
        self.batch = batch
        self.inv_thr = c64(1.0 / np.asarray(thresholds, dtype=np.float64))
        self.thr = np.array(thresholds, dtype=np.float64)
        self._all = np.ones(batch, dtype=bool)
        self.sums = new_sums(batch)

    def reset(self, idx: NDArray[np.bool_] | NDArray[np.intp] | None = None) -> None:
        """Zero the sums of members ``idx`` (None = all)."""
        sel = slice(None) if idx is None else idx
        self.sums["sums"][sel] = 0.0
        self.sums["counts"][sel] = 0.0
        self.sums["min_margin"][sel] = np.inf

    def update(self, perceived_ac: Array, perceived_sim: Array, envelope_hit: NDArray[Any],
               guard: NDArray[Any], violation: NDArray[Any], min_margin: Array,
               active: NDArray[np.bool_] | None = None) -> None:
        """Add one sim step. perceived_*: ``(B, 6)``; event flags ``(B,)``; margin ``(B,)`` [m].

        ``active`` ``(B,)``: only these members count this step (None: all)."""
        _accumulate_batch(self.sums, self.inv_thr, self.thr, c64(perceived_ac),
                          c64(perceived_sim), cbool(envelope_hit), cbool(guard),
                          cbool(violation), _per_member(min_margin, self.batch),
                          self._all if active is None else cbool(active))

    def merge(self, other: FidelityAccumulator, idx: NDArray[np.bool_] | None = None) -> None:
        """Add ``other``'s sums (e.g. an interval's) into this one (an episode's)."""
        a, o = self.sums, other.sums
        sel = slice(None) if idx is None else idx
        a["sums"][sel] += o["sums"][sel]
        a["counts"][sel] += o["counts"][sel]
        a["min_margin"][sel] = np.minimum(a["min_margin"][sel], o["min_margin"][sel])

    def summary(self) -> FidelityMetrics:
        """The :class:`FidelityMetrics` of the sums so far."""
        return summarise(self.sums)


def summarise(acc: np.ndarray) -> FidelityMetrics:
    """The :class:`FidelityMetrics` of ``(B,)`` :data:`SUMS` records."""
    s, c = np.moveaxis(acc["sums"], 1, 0), acc["counts"].T
    n = np.maximum(c[0], 1.0)[:, None]
    ms = s[0] / n
    mx, my = s[2] / n, s[3] / n
    vx = s[4] / n - mx * mx
    vy = s[5] / n - my * my
    cov = s[6] / n - mx * my
    with np.errstate(invalid="ignore", divide="ignore"):
        denom = np.sqrt(np.maximum(vx, 0.0) * np.maximum(vy, 0.0))
        corr = np.where(denom > 1e-12 * (1.0 + np.abs(mx * my)), cov / denom, 0.0)
    return FidelityMetrics(
        error_rms=np.sqrt(ms),
        perceived_error_rms=np.sqrt(ms.mean(axis=1)),
        above_threshold=s[1] / n,
        correlation=np.clip(corr, -1.0, 1.0),
        false_cues=s[7].copy(),
        envelope_hits=c[1].copy(),
        guard_activations=c[2].copy(),
        stroke_violations=c[3].copy(),
        min_margin=acc["min_margin"].copy(),
        steps=c[0].copy(),
    )
