"""The whole chain in compiled code: one member's sim step, an interval of sim steps with its
fidelity sums, and the batch drivers (serial and parallel over members).

At batch 1 a sim step is a few hundred floating-point operations, and the cost of calling into
compiled code (or numpy) once per concept would dominate it; at large batches the cost is the
arithmetic and the memory traffic. So the chain is compiled per member, index-based (a
member's row of every state array, never a view), with no allocation per sim step, and one
call advances every member by a whole interval:

    washout.washout_step_1 -> perception.vestibular_step_1 (aircraft)
      -> motion_base.base_step_1 (limits, servo, stroke guard, stroke check; either base)
      -> motion_base.cab_cues_step_1 -> perception.vestibular_step_1 (simulator)
      -> metrics.accumulate_1

It holds no physics of its own. The chain's constants are one typed record,
:class:`CoreModel`, its state another, :class:`CoreState`, made of the modules' own records;
the latest sim step's outputs of every member are a row of ``CoreState.step``
(:data:`STEP_COLUMNS`), which an interval may also copy into a trace (:data:`TRACE_COLUMNS`).

Determinism: members are independent and each is advanced by the same sequential code, so a
member's result does not depend on the batch size or on the thread count (no fastmath, no
reductions across members).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.physics.jit import A1, A2, A3, I1, I8, R2, record
from washout_gym.envs.physics.metrics import FIDELITY_SUMS, FidelitySums, accumulate_1
from washout_gym.envs.physics.motion_base import (
    BASE_MODEL,
    BASE_STATE,
    CAB_CUES_STATE,
    BaseModel,
    BaseState,
    CabCuesState,
    base_step_1,
    cab_cues_step_1,
)
from washout_gym.envs.physics.perception import (
    VESTIBULAR_STATE,
    VestibularState,
    vestibular_step_1,
)
from washout_gym.envs.physics.washout import WASHOUT_STATE, WashoutState, washout_step_1

Array = NDArray[np.float64]

STEP_COLUMNS: tuple[tuple[str, int], ...] = (
    ("command", 6),        # the washout's desired velocity [m/s S frame, rad/s Euler rates]
    ("perceived_ac", 6),   # perceived aircraft cues (metrics.CHANNELS; f with 1 g removed)
    ("perceived_sim", 6),  # perceived simulator cues
    ("f_sim", 3),          # cab specific force at the pilot's head [m/s², cab body axes]
    ("omega_sim", 3),      # cab body rate [rad/s, cab body axes]
    ("limits_neg", 6),     # position limits the base step used [m, rad; S frame]
    ("limits_pos", 6),
    ("margins", 6),        # leg margins [m] (SPMS) or axis margins [m, rad] (FSAA)
    ("envelope_hit", 1),   # events of the step, 0/1
    ("guard", 1),
    ("violation", 1),
)
"""Columns of a member's step record (``CoreState.step``): what the latest sim step produced."""

TRACE_COLUMNS: tuple[tuple[str, int], ...] = (*STEP_COLUMNS, ("pose", 6), ("velocity", 6),
                                              ("legs", 6))
"""Columns of a traced sim step: the step record, then the base's pose [m, rad; S frame],
servo velocity [m/s, rad/s] and leg lengths [m] after the step."""


def column_slices(columns: tuple[tuple[str, int], ...]) -> dict[str, slice]:
    """``{name: slice}`` of a column layout."""
    out, at = {}, 0
    for name, n in columns:
        out[name] = slice(at, at + n)
        at += n
    return out


STEP = column_slices(STEP_COLUMNS)
TRACE = column_slices(TRACE_COLUMNS)
STEP_SIZE = STEP["violation"].stop
TRACE_SIZE = TRACE["legs"].stop

# Compile-time constants of the kernels.
_CMD, _PAC, _PSIM, _FSIM = (STEP[k].start for k in ("command", "perceived_ac",
                                                    "perceived_sim", "f_sim"))
_MARG, _ENV, _GRD, _VIOL = (STEP[k].start for k in ("margins", "envelope_hit", "guard",
                                                    "violation"))
_TPOSE, _TVEL, _TLEGS = (TRACE[k].start for k in ("pose", "velocity", "legs"))
_BASE_COLS = np.array([STEP[k].start for k in ("limits_neg", "limits_pos", "margins",
                                               "envelope_hit", "guard", "violation")],
                      dtype=np.int64)


class CoreModel(NamedTuple):
    """The chain's constants: the motion base's (:class:`~.motion_base.BaseModel`) and the
    perception thresholds ``thr`` ``(6,)`` [m/s² x3, rad/s x3] with their inverses."""

    base: BaseModel
    inv_thr: Array
    thr: Array


CORE_MODEL = record(CoreModel, BASE_MODEL, A1, A1)
"""The numba type of :class:`CoreModel`."""


class CoreState(NamedTuple):
    """The chain's state for ``B`` members, made of the modules' records, and ``step``
    ``(B, STEP_SIZE)``: the latest sim step's outputs (:data:`STEP_COLUMNS`)."""

    washout: WashoutState
    base: BaseState
    cues: CabCuesState
    perception_ac: VestibularState
    perception_sim: VestibularState
    step: Array


CORE_STATE = record(CoreState, WASHOUT_STATE, BASE_STATE, CAB_CUES_STATE, VESTIBULAR_STATE,
                    VESTIBULAR_STATE, A2)
"""The numba type of :class:`CoreState`."""


@numba.njit(cache=True)
def sim_step_1(m: CoreModel, s: CoreState, b: int, f0: float, f1: float, f2: float,
               w0: float, w1: float, w2: float) -> None:  # pragma: no cover - compiled
    """One sim step of member ``b`` with the aircraft cues ``f`` [m/s², aircraft body axes,
    gravity included] and ``w`` [rad/s] (module docstring); the outputs go to ``s.step[b]``."""
    out = s.step
    washout_step_1(s.washout, b, f0, f1, f2, w0, w1, w2, s.base.pose, s.base.trig, out, _CMD)
    vestibular_step_1(s.perception_ac, b, f0, f1, f2, w0, w1, w2, out, _PAC)
    base_step_1(m.base, s.base, b, out, _CMD, out, _BASE_COLS)
    cab_cues_step_1(s.cues, s.base, b, out, _FSIM)
    vestibular_step_1(s.perception_sim, b, out[b, _FSIM], out[b, _FSIM + 1],
                      out[b, _FSIM + 2], out[b, _FSIM + 3], out[b, _FSIM + 4],
                      out[b, _FSIM + 5], out, _PSIM)


@numba.njit(cache=True)
def _min_margin(out: Array, b: int) -> float:  # pragma: no cover - compiled
    """The smallest of member ``b``'s six margins (NaN if any is NaN, as numpy's min)."""
    m = out[b, _MARG]
    for i in range(1, 6):
        v = out[b, _MARG + i]
        if v != v or v < m:
            m = v
        if m != m:
            break
    return m


@numba.njit(cache=True)
def interval_1(m: CoreModel, s: CoreState, b: int, bank: Array, row0: int, n: int,
               acc: FidelitySums, trace: Array, t0: int) -> None:  # pragma: no cover
    """``n`` sim steps of member ``b`` on the aircraft cues ``bank[row0 + j]`` (``f`` in
    columns 0-2, ``w`` in 3-5), each added to ``acc``; with a non-empty ``trace``
    ``(B, N, TRACE_SIZE)``, step ``j`` is also copied to ``trace[b, t0 + j]``."""
    out = s.step
    for j in range(n):
        r = row0 + j
        sim_step_1(m, s, b, bank[r, 0], bank[r, 1], bank[r, 2], bank[r, 3], bank[r, 4],
                   bank[r, 5])
        accumulate_1(acc, b, m.inv_thr, m.thr, out, _PAC, out, _PSIM, out[b, _ENV] != 0.0,
                     out[b, _GRD] != 0.0, out[b, _VIOL] != 0.0, _min_margin(out, b))
        if trace.shape[0] > 0:
            _trace_1(s, b, trace, t0 + j)


@numba.njit(cache=True)
def _trace_1(s: CoreState, b: int, trace: Array, t: int) -> None:  # pragma: no cover
    for i in range(s.step.shape[1]):
        trace[b, t, i] = s.step[b, i]
    for i in range(6):
        trace[b, t, _TPOSE + i] = s.base.pose[b, i]
        trace[b, t, _TVEL + i] = s.base.velocity[b, i]
        trace[b, t, _TLEGS + i] = s.base.legs[b, i]


@numba.njit((CORE_MODEL, CORE_STATE, R2, I1, I1, FIDELITY_SUMS, A3, I8, I8, I8), cache=True,
            nogil=True)
def advance_members(m: CoreModel, s: CoreState, bank: Array, rows: NDArray[np.int64],
                    steps: NDArray[np.int64], acc: FidelitySums, trace: Array, t0: int,
                    lo: int, hi: int) -> None:  # pragma: no cover - compiled
    """:func:`interval_1` for members ``lo <= b < hi``: ``steps[b]`` sim steps from bank row
    ``rows[b]``. Releases the GIL, so disjoint member ranges run in parallel on threads
    (:func:`~.jit.parallel_members`)."""
    for b in range(lo, hi):
        interval_1(m, s, b, bank, rows[b], steps[b], acc, trace, t0)
