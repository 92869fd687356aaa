"""Cue-fidelity metrics (SPEC section 6), shared by the reward and the evaluation.

Six perceived-cue channels, in this order: specific force x, y, z [m/s², body axes, static 1 g
removed] and angular rate roll, pitch, yaw [rad/s, body axes]. Each error is normalised by its
perception threshold, so "1" means "just noticeable".

:class:`FidelityAccumulator` keeps running sums per batch member (no Python loop over members)
so that an interval (the reward) and an episode (the evaluation) are summarised by the same code.
The per-step update is one compiled (numba) kernel, :func:`accumulate`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.physics.jit import A1, A2, A3, M1, c64, cbool

CHANNELS: tuple[str, ...] = ("fx", "fy", "fz", "p", "q", "r")
"""Perceived-cue channels: fx, fy, fz [m/s²], p, q, r [rad/s], pilot body axes."""

Array = NDArray[np.float64]


@numba.njit((A3, A2, A1, A1, A1, A2, A2, M1, M1, M1, A1, M1), cache=True)
def accumulate(sums: Array, counts: Array, min_margin: Array, inv_thr: Array, thr: Array,
               pa: Array, ps: Array, envelope_hit: NDArray[np.bool_], guard: NDArray[np.bool_],
               violation: NDArray[np.bool_], margin: Array,
               active: NDArray[np.bool_]) -> None:  # pragma: no cover - compiled
    """One sim step into the running sums (:meth:`FidelityAccumulator.update`), in place.

    ``sums`` ``(8, B, 6)``: e², [|e| > 1], x, y, x², y², xy, false cue (x = perceived aircraft
    ``pa``, y = perceived sim ``ps``, ``(B, 6)``; e = (y - x) / threshold); ``counts``
    ``(4, B)``: steps, envelope hits, guard activations, violations; ``min_margin`` ``(B,)``
    [m]; only members with ``active`` count.
    """
    for b in range(pa.shape[0]):
        if not active[b]:
            continue
        for c in range(6):
            x, y = pa[b, c], ps[b, c]
            e = (y - x) * inv_thr[c]
            sums[0, b, c] += e * e
            sums[1, b, c] += 1.0 if np.abs(e) > 1.0 else 0.0
            sums[2, b, c] += x
            sums[3, b, c] += y
            sums[4, b, c] += x * x
            sums[5, b, c] += y * y
            sums[6, b, c] += x * y
            sums[7, b, c] += 1.0 if (np.abs(y) > thr[c] and y * x < 0.0) else 0.0
        counts[0, b] += 1.0
        counts[1, b] += 1.0 if envelope_hit[b] else 0.0
        counts[2, b] += 1.0 if guard[b] else 0.0
        counts[3, b] += 1.0 if violation[b] else 0.0
        if margin[b] < min_margin[b]:
            min_margin[b] = margin[b]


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
        event (SPEC section 5, "what limit hit means").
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
    """

    def __init__(self, batch: int, thresholds: Array) -> None:
        self.batch = batch
        self.inv_thr = c64(1.0 / np.asarray(thresholds, dtype=np.float64))
        self.thr = np.array(thresholds, dtype=np.float64)
        self._all = np.ones(batch, dtype=bool)
        self._sums = np.zeros((8, batch, 6))  # e², above, x, y, xx, yy, xy, false
        self._counts = np.zeros((4, batch))   # steps, envelope, guard, violation
        self._min_margin = np.full(batch, np.inf)

    def reset(self, idx: NDArray[np.bool_] | NDArray[np.intp] | None = None) -> None:
        sel = slice(None) if idx is None else idx
        self._sums[:, sel] = 0.0
        self._counts[:, sel] = 0.0
        self._min_margin[sel] = np.inf

    def update(self, perceived_ac: Array, perceived_sim: Array, envelope_hit: Array,
               guard: Array, violation: Array, min_margin: Array,
               active: NDArray[np.bool_] | None = None) -> None:
        """Add one sim step. perceived_*: ``(B, 6)``; event flags ``(B,)``; margin ``(B,)`` [m].

        ``active`` ``(B,)``: only these members count this step (None: all)."""
        accumulate(self._sums, self._counts, self._min_margin, self.inv_thr, self.thr,
                   c64(perceived_ac), c64(perceived_sim), cbool(envelope_hit), cbool(guard),
                   cbool(violation), _per_member(min_margin, self.batch),
                   self._all if active is None else cbool(active))

    def merge(self, other: FidelityAccumulator, idx: NDArray[np.bool_] | None = None) -> None:
        """Add ``other``'s sums (e.g. an interval's) into this one (an episode's)."""
        if idx is None:
            self._sums += other._sums
            self._counts += other._counts
            np.minimum(self._min_margin, other._min_margin, out=self._min_margin)
        else:
            self._sums[:, idx] += other._sums[:, idx]
            self._counts[:, idx] += other._counts[:, idx]
            self._min_margin[idx] = np.minimum(self._min_margin[idx], other._min_margin[idx])

    def mean_squared_error(self) -> Array:
        """``(B, 6)`` mean squared normalised perceived error so far (0 where no steps)."""
        n = np.maximum(self._counts[0], 1.0)[:, None]
        return self._sums[0] / n

    def summary(self) -> FidelityMetrics:
        s, c = self._sums, self._counts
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
            min_margin=self._min_margin.copy(),
            steps=c[0].copy(),
        )
