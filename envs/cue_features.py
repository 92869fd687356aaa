"""Multi-timescale features of the aircraft cues: what the observation shows of the *context*
(which channel is excited, in which frequency band, sustained or transient; docs/physics.md
§8.4 and the addendum on causality).

Per channel c of the aircraft cue x (fx, fy, fz [m/s², body axes, upright 1 g removed], p, q, r
[rad/s]; :data:`~washout_gym.envs.physics.metrics.CHANNELS`), one sim step at a time and
causally (nothing but past and present samples):

* four first-order low-passes ``L_k`` with time constants :data:`TAUS` (0.5, 2, 8, 30 s);
* four bands, ``B_0 = x - L_0`` (periods below ~3 s), ``B_1 = L_0 - L_1``, ``B_2 = L_1 - L_2``,
  ``B_3 = L_2 - L_3`` (periods up to ~3 min), and the sustained level ``L_3``;
* each band's energy ``E_k``, a first-order average of ``B_k²`` over :data:`ENERGY_TAUS`
  (1, 4, 16, 30 s: a few periods of the band).

The features are ``log(1 + sqrt(E_k) / thr_c)`` for the four bands and ``asinh(L_3 / thr_c)``
for the sustained level, with ``thr_c`` the channel's perception threshold: dimensionless,
0 for no motion, about 1 at a just-noticeable level, growing logarithmically beyond (a 1 g
sustained surge reads ~4.7). 6 channels x 5 = 30 numbers, in the order channel-major
(fx: bands 0-3, sustained; fy: ...).

Discretisation: each average is the exact discrete first-order low-pass of a
sample-and-hold input, ``y += (1 - exp(-dt / tau)) (u - y)``. At the start of an episode the
low-passes take the first sample (the aircraft is taken to have flown steadily before) and the
energies are zero, so a steady trimmed flight reads as sustained, not as a step.

Tabulated (:func:`tabulate_into`): the features are a function of the scenario and of the
sim steps flown alone (an episode starts at its scenario's first sample; nothing the agent or
the motion base does enters them), and the observation shows them only at the end of an agent
step. So an environment computes them once per scenario, by these kernels in this order, at
every whole agent step of it (bit for bit what stepping them with the episode gives), and its
compiled step reads the table instead of running 48 low-passes per sim step and 54
transcendental functions per agent step; past the scenario's end (a member stepped on after its
episode, holding the last sample) it steps them from the state at the end, as before.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.physics.jit import A2, F8, I1, I8, R2, Record, kernel, records, struct

Array = NDArray[np.float64]

TAUS: tuple[float, ...] = (0.5, 2.0, 8.0, 30.0)
"""Time constants of the four low-passes [s]."""

ENERGY_TAUS: tuple[float, ...] = (1.0, 4.0, 16.0, 30.0)
"""Averaging time constants of the four band energies [s]."""

N_BANDS = len(TAUS)
N_FEATURES = 6 * (N_BANDS + 1)
"""Features per member: 6 channels x (4 band levels + the sustained level)."""

FEATURE_NAMES: tuple[str, ...] = tuple(
    f"{c}_{part}" for c in ("fx", "fy", "fz", "p", "q", "r")
    for part in (*(f"band{k}" for k in range(N_BANDS)), "sustained"))
"""Name of each feature, in order."""

CUE_FEATURES = struct([("lp", np.float64, (N_BANDS, 6)), ("energy", np.float64, (N_BANDS, 6))])
"""One member's feature state (record type): the low-passes ``L_k`` [the channel's unit] and the
band energies ``E_k`` [its square], per channel."""

FEATURE_MODEL = struct([("a_lp", np.float64, (N_BANDS,)), ("a_energy", np.float64, (N_BANDS,)),
                        ("inv_thr", np.float64, (6,))])
"""The features' constants (record type): the low-passes' and energies' update factors
``1 - exp(-dt / tau)`` and the inverse perception thresholds [1/(m/s²) x3, 1/(rad/s) x3]."""


def feature_model(dt: float, thresholds: Array) -> np.ndarray:
    """``(1,)`` the :data:`FEATURE_MODEL` record for sim step ``dt`` [s] and the perception
    ``thresholds`` ``(6,)`` [m/s² x3, rad/s x3]."""
    thr = np.asarray(thresholds, dtype=np.float64)
    if thr.shape != (6,) or not (np.isfinite(thr).all() and (thr > 0).all()):
        raise ValueError(f"thresholds must be 6 positive numbers, got {thresholds!r}")
    m = np.zeros(1, dtype=FEATURE_MODEL)
    m["a_lp"] = [1.0 - math.exp(-dt / t) for t in TAUS]
    m["a_energy"] = [1.0 - math.exp(-dt / t) for t in ENERGY_TAUS]
    m["inv_thr"] = 1.0 / thr
    return m


@kernel()
def features_reset_1(s: Record, bank: Array, row: int, g: float) -> None:  # pragma: no cover
    """A member's feature state at the start of an episode whose first sample is scenario bank
    row ``row`` (columns f [m/s², gravity included], omega [rad/s]): every low-pass at that
    cue (upright 1 g removed), every energy 0."""
    for c in range(6):
        x = bank[row, c] + (g if c == 2 else 0.0)
        for k in range(N_BANDS):
            s.lp[k, c] = x
            s.energy[k, c] = 0.0


@kernel()
def features_step_1(fm: Record, s: Record, bank: Array, row: int,
                    g: float) -> None:  # pragma: no cover - compiled
    """One sim step of a member's feature state with the aircraft cue of scenario bank row
    ``row`` (module docstring; upright 1 g removed from f_z with ``g`` [m/s²])."""
    for c in range(6):
        prev = bank[row, c] + (g if c == 2 else 0.0)
        for k in range(N_BANDS):
            lp = s.lp[k, c] + fm.a_lp[k] * (prev - s.lp[k, c])
            s.lp[k, c] = lp
            band = prev - lp
            s.energy[k, c] += fm.a_energy[k] * (band * band - s.energy[k, c])
            prev = lp


@kernel()
def features_out_1(fm: Record, s: Record, out: Array, col: int) -> None:  # pragma: no cover
    """A member's :data:`N_FEATURES` features (module docstring) into ``out[col:]``."""
    i = col
    for c in range(6):
        inv = fm.inv_thr[c]
        for k in range(N_BANDS):
            out[i] = np.log1p(np.sqrt(max(s.energy[k, c], 0.0)) * inv)
            i += 1
        out[i] = np.arcsinh(s.lp[N_BANDS - 1, c] * inv)
        i += 1


@kernel((records(FEATURE_MODEL), R2, I1, I1, I1, I8, F8, A2, records(CUE_FEATURES)))
def _tabulate(fm: np.ndarray, bank: Array, offsets: NDArray[np.int64],
              lengths: NDArray[np.int64], rows: NDArray[np.int64], substeps: int, g: float,
              table: Array, ends: np.ndarray) -> None:  # pragma: no cover - compiled
    """:func:`tabulate_into` in compiled code: scenario ``i``'s features after every
    ``substeps`` of its sim steps into ``table[rows[i]:]``, its state after its last sample
    into ``ends[i]`` (the episode's own kernels, in the episode's order)."""
    for i in range(offsets.shape[0]):
        s = ends[i]
        features_reset_1(s, bank, offsets[i], g)
        row = rows[i]
        for r in range(lengths[i]):
            features_step_1(fm[0], s, bank, offsets[i] + r, g)
            if (r + 1) % substeps == 0:
                features_out_1(fm[0], s, table[row], 0)
                row += 1


def feature_rows(lengths: NDArray[np.int64], substeps: int) -> NDArray[np.int64]:
    """The first table row of each scenario of ``lengths`` [sim steps] laid out one after the
    other (:func:`tabulate_into`), with the table's row count appended: ``(S + 1,)``."""
    counts = np.asarray(lengths, dtype=np.int64) // int(substeps)
    return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def tabulate_into(fm: np.ndarray, bank: Array, offsets: NDArray[np.int64],
                  lengths: NDArray[np.int64], rows: NDArray[np.int64], substeps: int,
                  g: float, table: Array, ends: np.ndarray) -> None:
    """The features of whole scenarios (module docstring, *Tabulated*): scenario ``i`` is bank
    rows ``offsets[i] .. offsets[i] + lengths[i]`` (f [m/s², gravity included], omega
    [rad/s]); ``fm`` the ``(1,)`` :data:`FEATURE_MODEL` record, ``g`` [m/s²].

    Writes its features after ``(j + 1) substeps`` sim steps to ``table[rows[i] + j]`` (``j <
    lengths[i] // substeps``; ``table`` ``(R, N_FEATURES)`` float64) and its state after its
    last sample to ``ends[i]`` (a :data:`CUE_FEATURES` record). Memory: ``N_FEATURES`` float64
    per ``substeps`` bank rows."""
    offsets = np.ascontiguousarray(offsets, dtype=np.int64)
    lengths = np.ascontiguousarray(lengths, dtype=np.int64)
    rows = np.ascontiguousarray(rows, dtype=np.int64)
    if substeps < 1 or not (offsets.shape == lengths.shape == rows.shape == ends.shape):
        raise ValueError(f"need substeps >= 1 and one offset, length, row and end per "
                         f"scenario; got {substeps}, {offsets.shape}, {lengths.shape}, "
                         f"{rows.shape}, {ends.shape}")
    need = rows + lengths // substeps
    if table.shape[1:] != (N_FEATURES,) or (need.size and need.max() > table.shape[0]):
        raise ValueError(f"the table {table.shape} does not hold rows up to "
                         f"{int(need.max()) if need.size else 0} of {N_FEATURES} features")
    ro = bank.view()
    ro.setflags(write=False)
    _tabulate(fm, ro, offsets, lengths, rows, int(substeps), float(g), table, ends)


def features_of(x: NDArray[np.float64], dt: float, thresholds: Array) -> NDArray[np.float64]:
    """The features after every sample of a whole cue history ``x`` ``(N, 6)`` (the module's
    definition in numpy, for tests and analysis): ``(N, N_FEATURES)``."""
    x = np.asarray(x, dtype=np.float64)
    a_lp = 1.0 - np.exp(-dt / np.asarray(TAUS))
    a_e = 1.0 - np.exp(-dt / np.asarray(ENERGY_TAUS))
    inv = 1.0 / np.asarray(thresholds, dtype=np.float64)
    lp = np.repeat(x[:1], N_BANDS, axis=0)
    energy = np.zeros((N_BANDS, 6))
    out = np.empty((x.shape[0], N_FEATURES))
    for n in range(x.shape[0]):
        prev = x[n]
        for k in range(N_BANDS):
            lp[k] = lp[k] + a_lp[k] * (prev - lp[k])
            band = prev - lp[k]
            energy[k] += a_e[k] * (band * band - energy[k])
            prev = lp[k]
        f = np.concatenate([np.log1p(np.sqrt(np.maximum(energy, 0.0)) * inv),
                            np.arcsinh(lp[-1] * inv)[None]], axis=0)   # (5, 6)
        out[n] = f.T.reshape(-1)
    return out
