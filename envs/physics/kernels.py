"""The whole chain in compiled code: one member's sim step, an interval of sim steps with its
fidelity sums, and the batch drivers (serial and parallel over members).

At batch 1 a sim step is a few hundred floating-point operations, and the cost of calling into
compiled code (or numpy) once per concept would dominate it; at large batches the cost is the
arithmetic and the memory traffic. So the chain is compiled per member, index-based (a
member's row of every state array, never a view), with no allocation per sim step, and one
call advances every member by a whole interval:

    washout.washout_step_1 -> motion_command.motion_command_1 (the agent's residual or
      direct motion command, if the env has one) -> perception.vestibular_step_1 (aircraft)
      -> motion_base.base_step_1 (limits, servo, stroke guard, stroke check; either base)
      -> motion_base.cab_cues_step_1 -> perception.vestibular_step_1 (simulator)
      -> metrics.accumulate_1

It holds no physics of its own. The chain's constants are one typed record,
:data:`CORE_MODEL`, a member's state another, :data:`CORE`, each made of the modules' own
records; the latest sim step's outputs of a member are its ``step`` field
(:data:`STEP_COLUMNS`), which an interval may also copy into a trace (:data:`TRACE_COLUMNS`).

Determinism: members are independent and each is advanced by the same sequential code, so a
member's result does not depend on the batch size or on the thread count (no fastmath, no
reductions across members; the parallel drivers give each member to one thread).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.physics.jit import A3, I1, I8, R2, Record, kernel, records, struct
from washout_gym.envs.physics.metrics import SUMS, accumulate_1
from washout_gym.envs.physics.motion_base import (
    BASE,
    BASE_MODEL,
    CAB_CUES,
    CAB_CUES_MODEL,
    base_step_1,
    cab_cues_step_1,
    pose_kinematics_1,
)
from washout_gym.envs.physics.motion_command import (
    MOTION,
    MOTION_MODEL,
    motion_command_1,
    reset_motion_1,
)
from washout_gym.envs.physics.perception import VESTIBULAR, VESTIBULAR_MODEL, vestibular_step_1
from washout_gym.envs.physics.washout import WASHOUT, washout_step_1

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
_CMD, _PAC, _PSIM, _FSIM, _BASE = (STEP[k].start for k in (
    "command", "perceived_ac", "perceived_sim", "f_sim", "limits_neg"))
_MARG, _ENV, _GRD, _VIOL = (STEP[k].start for k in ("margins", "envelope_hit", "guard",
                                                    "violation"))
_TPOSE, _TVEL, _TLEGS = (TRACE[k].start for k in ("pose", "velocity", "legs"))
assert [STEP[k].start - _BASE for k in ("limits_pos", "margins", "envelope_hit", "guard",
                                        "violation")] == [6, 12, 18, 19, 20]  # base_step_1

CORE_MODEL = struct([("base", BASE_MODEL), ("cues", CAB_CUES_MODEL),
                     ("perception", VESTIBULAR_MODEL),
                     ("inv_thr", np.float64, (6,)), ("thr", np.float64, (6,)),
                     ("g", np.float64), ("dt", np.float64),
                     ("oto_rest", np.float64, (3, 3)), ("can_rest", np.float64, (4, 3)),
                     ("motion", MOTION_MODEL)])
"""The chain's constants (record type): the motion base's, the cab cues' and the perception
models' records (the same models on both sides), the perception thresholds [m/s² x3, rad/s x3]
with their inverses, g [m/s²], dt [s], and the perception models' state at rest and level
(the same for both sides and every member), and the motion-command mode's constants
(:data:`~.motion_command.MOTION_MODEL`; mode ``none`` unless an env sets one)."""

CORE = struct([("washout", WASHOUT), ("base", BASE), ("cues", CAB_CUES),
               ("perception_ac", VESTIBULAR), ("perception_sim", VESTIBULAR),
               ("step", np.float64, (STEP_SIZE,)), ("motion", MOTION)])
"""One member's whole chain (record type): the modules' records, ``step``, the latest
sim step's outputs (:data:`STEP_COLUMNS`), and ``motion``, its motion command
(:data:`~.motion_command.MOTION`)."""

_MODELS, _CORES, _SUMS = records(CORE_MODEL), records(CORE), records(SUMS)


@kernel()
def sim_step_1(m: Record, r: Record, f0: float, f1: float, f2: float, w0: float, w1: float,
               w2: float) -> None:  # pragma: no cover - compiled
    """One sim step of one member (its :data:`CORE` record ``r``; constants ``m``) with the
    aircraft cues ``f`` [m/s², aircraft body axes, gravity included] and ``w`` [rad/s] (module
    docstring); the outputs go to ``r.step``."""
    out, base = r.step, r.base
    washout_step_1(r.washout, m.g, m.dt, f0, f1, f2, w0, w1, w2, base.pose, base.trig, out,
                   _CMD)
    motion_command_1(m.motion, r.motion, r.washout, base.command, out, _CMD)
    vestibular_step_1(r.perception_ac, m.perception, m.g, True, f0, f1, f2, w0, w1, w2, out,
                      _PAC)
    base_step_1(m.base, base, out, _CMD, out, _BASE)
    cab_cues_step_1(r.cues, m.cues, base, out, _FSIM)
    vestibular_step_1(r.perception_sim, m.perception, m.g, True, out[_FSIM], out[_FSIM + 1],
                      out[_FSIM + 2], out[_FSIM + 3], out[_FSIM + 4], out[_FSIM + 5], out,
                      _PSIM)


@kernel()
def reset_1(m: Record, r: Record) -> None:  # pragma: no cover - compiled
    """One member back to neutral, at rest: washout states zero (its parameters stay), the
    base at the neutral pose with its kinematics, cab cues at rest, both perception models in
    their rest state, the step record zero."""
    r.washout.xu[:, :] = 0.0
    r.washout.st[:] = 0.0
    base = r.base
    base.pose[:] = 0.0
    base.velocity[:] = 0.0
    base.command[:] = 0.0
    pose_kinematics_1(m.base, base)
    r.cues.prev_velocity[:] = 0.0
    r.cues.prev_rate[:] = 0.0
    for p in (r.perception_ac, r.perception_sim):
        p.oto_xu[:, :] = m.oto_rest
        p.can_xu[:, :] = m.can_rest
    r.step[:] = 0.0
    reset_motion_1(r.motion)


@kernel((_MODELS, _CORES, I1))
def reset_members(m: np.ndarray, s: np.ndarray,
                  members: NDArray[np.int64]) -> None:  # pragma: no cover - compiled
    """:func:`reset_1` for ``members``."""
    for i in range(members.shape[0]):
        reset_1(m[0], s[members[i]])


@kernel()
def _min_margin(out: Array) -> float:  # pragma: no cover - compiled
    """The smallest of a step record's six margins (NaN if any is NaN, as numpy's min)."""
    m = out[_MARG]
    for i in range(1, 6):
        v = out[_MARG + i]
        if v != v or v < m:
            m = v
        if m != m:
            break
    return m


@kernel()
def step_1(m: Record, r: Record, f0: float, f1: float, f2: float, w0: float, w1: float,
           w2: float, acc: Record) -> None:  # pragma: no cover - compiled
    """One sim step of one member (record ``r``; :func:`sim_step_1`) added to its sums
    ``acc`` (records and numbers only: no array reference to count in the hot loop)."""
    out = r.step
    sim_step_1(m, r, f0, f1, f2, w0, w1, w2)
    accumulate_1(acc, m.inv_thr, m.thr, out, _PAC, out, _PSIM, out[_ENV] != 0.0,
                 out[_GRD] != 0.0, out[_VIOL] != 0.0, _min_margin(out))


@kernel()
def trace_1(r: Record, trace: Array, b: int, t: int) -> None:  # pragma: no cover
    """Member ``b``'s latest sim step (record ``r``) into ``trace[b, t]`` (:data:`TRACE`)."""
    out = r.step
    for i in range(out.shape[0]):
        trace[b, t, i] = out[i]
    for i in range(6):
        trace[b, t, _TPOSE + i] = r.base.pose[i]
        trace[b, t, _TVEL + i] = r.base.velocity[i]
        trace[b, t, _TLEGS + i] = r.base.legs[i]


@kernel()
def interval_1(m: Record, r: Record, bank: Array, row0: int, n: int, acc: Record,
               trace: Array, b: int, t0: int) -> None:  # pragma: no cover - compiled
    """``n`` sim steps of one member (:func:`step_1`) on the aircraft cues ``bank[row0 + j]``
    (``f`` in columns 0-2, ``w`` in 3-5); with a non-empty ``trace`` ``(B, N, TRACE_SIZE)``,
    step ``j`` is also copied to ``trace[b, t0 + j]``."""
    tracing = trace.shape[0] > 0
    for j in range(n):
        k = row0 + j
        step_1(m, r, bank[k, 0], bank[k, 1], bank[k, 2], bank[k, 3], bank[k, 4], bank[k, 5],
               acc)
        if tracing:
            trace_1(r, trace, b, t0 + j)


_ADVANCE = (_MODELS, _CORES, R2, I1, I1, _SUMS, A3, I8)


@kernel(_ADVANCE)
def advance_members(m: np.ndarray, s: np.ndarray, bank: Array, rows: NDArray[np.int64],
                    steps: NDArray[np.int64], acc: np.ndarray, trace: Array,
                    t0: int) -> None:  # pragma: no cover - compiled
    """:func:`interval_1` for every member ``b``: ``steps[b]`` sim steps from bank row
    ``rows[b]``, on one thread."""
    for b in range(s.shape[0]):
        interval_1(m[0], s[b], bank, rows[b], steps[b], acc[b], trace, b, t0)


@kernel((*_ADVANCE, I8), parallel=True)
def advance_members_parallel(m: np.ndarray, s: np.ndarray, bank: Array,
                             rows: NDArray[np.int64], steps: NDArray[np.int64],
                             acc: np.ndarray, trace: Array, t0: int,
                             n_threads: int) -> None:  # pragma: no cover - compiled
    """:func:`advance_members` with the members spread over numba's threads (as many
    as :func:`~washout_gym.envs.physics.jit.run_members` sets; ``n_threads`` is for the
    record)."""
    for b in numba.prange(s.shape[0]):
        interval_1(m[0], s[b], bank, rows[b], steps[b], acc[b], trace, b, t0)
