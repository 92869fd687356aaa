"""The batched physics core: the whole signal chain (docs/physics.md §3) for B members.

    aircraft cues at the pilot station (f_ac, omega_ac)
      -> FSAA washout (washout.py) with the current parameters
      -> motion-base limiter, servo, integration (motion_base.py; SPMS emulation or FSAA)
      -> cab cues at the pilot's head (motion_base.cab_cues_step_1)
      -> vestibular models on both aircraft and cab cues (perception.py)

Every array has a leading batch axis; a batch of one is the single environment, and the native
vector environment is the same object with a larger batch. :class:`MotionCueingCore` holds a
member's whole chain as one typed record (:data:`~.kernels.CORE`, made of the modules' own
records; each module's object works in its field) and advances them in compiled code, a whole
interval of sim steps per call (:meth:`MotionCueingCore.advance`), members spread over threads
for large batches.
:func:`simulate` runs whole recordings through the core (the reference drive without any
environment around it), optionally with a parameter schedule, on the same compiled code as the
environments: replaying an episode's parameters gives its time histories bit for bit.

Perceived specific force is computed on f + (0, 0, g) [m/s², body axes], the deviation from an
upright 1 g: the vestibular models are linear, so the perceived *error* is the same either way,
but the false-cue and threshold tests need the cue without its static part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from washout_gym.envs.config import PARAM_NAMES, SimConfig, WashoutParams
from washout_gym.envs.physics.filters import IndexLike
from washout_gym.envs.physics.jit import MemberRunner
from washout_gym.envs.physics.kernels import (
    CORE,
    CORE_MODEL,
    STEP,
    TRACE,
    TRACE_SIZE,
    advance_members,
    advance_members_parallel,
    reset_members,
)
from washout_gym.envs.physics.metrics import FidelityAccumulator, FidelityMetrics, new_sums
from washout_gym.envs.physics.motion_base import BaseStep, CabCues, MotionBase, make_base
from washout_gym.envs.physics.perception import VestibularModel
from washout_gym.envs.physics.washout import FSAAWashout

Array = NDArray[np.float64]

_NO_TRACE = np.zeros((0, 0, TRACE_SIZE))


@dataclass(frozen=True)
class CoreStep:
    """One sim step's outputs, ``(B, ...)``.

    base: the motion base's step (pose, velocity, limits, margins, events).
    command: ``(B, 6)`` the washout's desired velocity (before limiting) [m/s S frame, rad/s].
    f_sim, omega_sim: ``(B, 3)`` cab cues at the pilot's head [m/s², rad/s; cab body axes].
    perceived_ac, perceived_sim: ``(B, 6)`` perceived cues (metrics.CHANNELS order).
    """

    base: BaseStep
    command: Array
    f_sim: Array
    omega_sim: Array
    perceived_ac: Array
    perceived_sim: Array


def bank_of(f_ac: ArrayLike, omega_ac: ArrayLike) -> tuple[Array, NDArray[np.int64], int]:
    """Recordings ``(B, N, 3)`` as one read-only cue bank ``(B N, 6)`` (f [m/s²] then omega
    [rad/s], member after member), the first row of each member, and N."""
    f = np.asarray(f_ac, dtype=np.float64)
    w = np.asarray(omega_ac, dtype=np.float64)
    if f.ndim != 3 or f.shape[2] != 3 or w.shape != f.shape:
        raise ValueError(f"need f_ac and omega_ac of one shape (B, N, 3); got {f.shape}, "
                         f"{w.shape}")
    B, N, _ = f.shape
    bank = np.ascontiguousarray(np.concatenate([f, w], axis=2).reshape(B * N, 6))
    bank.setflags(write=False)
    return bank, np.arange(B, dtype=np.int64) * N, N


class MotionCueingCore:
    """The chain of docs/physics.md §3 for ``batch`` independent members.

    Args:
        batch: number of members B.
        sim: the chain's configuration (base, limit method, stroke guard, dt, threads, ...).
        params: initial washout parameters, a :class:`WashoutParams` or a ``(P,)``/``(B, P)``
            array in :data:`PARAM_NAMES` order.

    Attributes:
        model: ``(1,)`` the :data:`~.kernels.CORE_MODEL` record. state: ``(B,)``
            :data:`~.kernels.CORE` records; ``washout``, ``base``, ``cues``,
            ``perception_ac`` and ``perception_sim`` work in their fields.
        threads: the most threads a large batch is spread over (:func:`~.jit.threads` of
            ``sim.threads``). runner: the :class:`~.jit.MemberRunner` that picks one thread or
            several for each call (``sim.threads: 0``: by their measured cost).
    """

    def __init__(self, batch: int, sim: SimConfig, params: WashoutParams | Array) -> None:
        self.batch = batch
        self.sim = sim
        self.dt = sim.dt
        self.state = np.zeros(batch, dtype=CORE)
        st = self.state
        self.washout = FSAAWashout(batch, sim.dt, sim.g, state=st["washout"],
                                   scheme=sim.translational_scheme, head=sim.pilot_head)
        self.base: MotionBase = make_base(batch, sim, st["base"])
        self.cues = CabCues(batch, sim, st["cues"])
        self.perception_ac = VestibularModel(sim.perception, batch, sim.dt, remove_gravity=True,
                                             g=sim.g, state=st["perception_ac"])
        self.perception_sim = VestibularModel(sim.perception, batch, sim.dt,
                                              remove_gravity=True, g=sim.g,
                                              state=st["perception_sim"])
        self.thresholds = np.asarray(self.perception_ac.thresholds, dtype=np.float64)
        m = np.zeros(1, dtype=CORE_MODEL)
        m["base"], m["cues"] = self.base.model, self.cues.model
        m["perception"] = self.perception_ac.model
        m["inv_thr"], m["thr"] = 1.0 / self.thresholds, self.thresholds
        m["g"], m["dt"] = sim.g, sim.dt
        m["oto_rest"], m["can_rest"] = self.perception_ac.rest
        self.model = m
        self.runner = MemberRunner(sim.threads)
        self.threads = self.runner.threads
        self._scratch = new_sums(batch)
        self.set_params(params)

    @property
    def params(self) -> Array:
        """A copy of the ``(B, P)`` washout parameters in force."""
        return self.washout.params

    def set_params(self, params: WashoutParams | ArrayLike, idx: IndexLike = None) -> None:
        """New washout parameters for members ``idx`` (None = all; filter states carry over):
        a :class:`WashoutParams`, ``(P,)`` or ``(len(idx), P)``."""
        p = params.vector() if isinstance(params, WashoutParams) else np.asarray(params, float)
        self.washout.set_params(p, idx)

    def reset(self, idx: NDArray[np.bool_] | NDArray[np.intp] | None = None) -> None:
        """Return members ``idx`` (all if None) to neutral and at rest: washout states zero,
        perception in its rest state (:func:`~.kernels.reset_1`); parameters stay."""
        members = np.arange(self.batch, dtype=np.int64)
        if idx is not None:
            members = np.ascontiguousarray(members[idx])
        reset_members(self.model, self.state, members)

    def advance(self, bank: Array, rows: NDArray[np.int64], steps: NDArray[np.int64],
                sums: np.ndarray, trace: Array | None = None, trace_offset: int = 0) -> None:
        """Advance member ``b`` by ``steps[b]`` sim steps on the cues ``bank[rows[b] + j]``
        (a read-only ``(M, 6)`` bank: f [m/s², aircraft body axes, gravity included] then
        omega [rad/s]), adding every step to ``sums`` (``(B,)`` :data:`~.metrics.SUMS`
        records); with ``trace`` ``(B, N,
        TRACE_SIZE)``, step ``j`` is written to ``trace[b, trace_offset + j]``. One compiled
        call; members in parallel when the batch is large and that pays
        (:class:`~.jit.MemberRunner`)."""
        tr = _NO_TRACE if trace is None else trace
        self.runner(advance_members, advance_members_parallel,
                    (self.model, self.state, bank, rows, steps, sums, tr, trace_offset),
                    self.batch, float(steps.sum()))

    def run(self, f_ac: ArrayLike, omega_ac: ArrayLike, sums: np.ndarray | None = None,
            trace: bool = False) -> Array | None:
        """Advance every member through its recording ``(B, n, 3)`` (f [m/s², aircraft body
        axes, gravity included], omega [rad/s]) into ``sums`` (None: discarded); returns the
        trace ``(B, n, TRACE_SIZE)`` if asked."""
        bank, rows, n = bank_of(f_ac, omega_ac)
        out = np.empty((self.batch, n, TRACE_SIZE)) if trace else None
        self.advance(bank, rows, np.full(self.batch, n, dtype=np.int64),
                     self._scratch if sums is None else sums, out)
        return out

    def step(self, f_ac: ArrayLike, omega_ac: ArrayLike) -> CoreStep:
        """One sim step. f_ac ``(B, 3)`` [m/s², aircraft body axes, gravity included];
        omega_ac ``(B, 3)`` [rad/s, aircraft body axes]."""
        B = self.batch
        f, w = np.asarray(f_ac, dtype=np.float64), np.asarray(omega_ac, dtype=np.float64)
        if f.shape != (B, 3) or w.shape != (B, 3):
            raise ValueError(f"need f_ac ({B}, 3), omega_ac ({B}, 3); got {f.shape}, {w.shape}")
        tr = self.run(f[:, None], w[:, None], trace=True)
        assert tr is not None
        return core_step_of(tr[:, 0])


def core_step_of(row: Array) -> CoreStep:
    """A :class:`CoreStep` from traced sim-step rows ``(B, TRACE_SIZE)``."""
    def col(k: str) -> Array:
        return row[:, TRACE[k]].copy()

    base = BaseStep(col("pose"), col("velocity"), col("limits_neg"), col("limits_pos"),
                    col("margins"), row[:, TRACE["envelope_hit"].start] != 0.0,
                    row[:, TRACE["guard"].start] != 0.0, row[:, TRACE["violation"].start] != 0.0,
                    col("legs"))
    return CoreStep(base, col("command"), col("f_sim"), col("omega_sim"), col("perceived_ac"),
                    col("perceived_sim"))


@dataclass(frozen=True)
class SimulationResult:
    """Time histories of :func:`simulate` (python-control style), ``(B, N, ...)``.

    t ``(N,)`` [s]; pose, velocity ``(B, N, 6)`` (S frame); legs ``(B, N, 6)`` [m];
    command ``(B, N, 6)`` the washout's desired velocity; limits_neg, limits_pos, margins
    ``(B, N, 6)``; f_sim, omega_sim ``(B, N, 3)``; perceived_ac, perceived_sim ``(B, N, 6)``;
    envelope_hit, guard, violation ``(B, N)``; params ``(B, N, P)`` the parameters in force at
    each step; metrics over the whole run.
    """

    t: Array
    pose: Array
    velocity: Array
    legs: Array
    command: Array
    limits_neg: Array
    limits_pos: Array
    margins: Array
    f_sim: Array
    omega_sim: Array
    perceived_ac: Array
    perceived_sim: Array
    envelope_hit: NDArray[np.bool_]
    guard: NDArray[np.bool_]
    violation: NDArray[np.bool_]
    params: Array
    metrics: FidelityMetrics


def _schedule(params: ArrayLike, batch: int, n: int, every: int) -> Array:
    """A parameter schedule as ``(B, K, P)`` with K = ceil(n / every) rows."""
    if not (isinstance(every, (int, np.integer)) and every >= 1):
        raise ValueError(f"params_every must be a whole number of sim steps >= 1, got "
                         f"{every!r}")
    p = np.asarray(params, dtype=np.float64)
    if p.ndim == 2:
        p = np.broadcast_to(p, (batch, *p.shape))
    k = -(-n // every)
    if p.ndim != 3 or p.shape[0] != batch or p.shape[2] != len(PARAM_NAMES) \
            or p.shape[1] < k:
        raise ValueError(f"params must have shape (K, {len(PARAM_NAMES)}) or ({batch}, K, "
                         f"{len(PARAM_NAMES)}) with K >= {k} (one row per {every} sim steps "
                         f"of {n}); got {np.shape(params)}")
    return p


def simulate(core: MotionCueingCore, f_ac: Array, omega_ac: Array, reset: bool = True,
             params: ArrayLike | None = None, params_every: int = 1,
             motion: ArrayLike | None = None) -> SimulationResult:
    """Run recordings through the core. f_ac, omega_ac: ``(B, N, 3)`` or ``(N, 3)`` sampled at
    ``core.dt`` (aircraft body axes, pilot station).

    ``params``: an optional schedule of washout parameters, ``(K, P)`` or ``(B, K, P)``
    (:data:`PARAM_NAMES` order, SI): row ``j`` is set (:meth:`MotionCueingCore.set_params`)
    before sim step ``j * params_every``. With the parameters an env episode used at each
    agent step and ``params_every`` = its sim steps per agent step, the result is that
    episode's time histories and metrics, bit for bit (same compiled code; the metrics are
    summed per interval and merged, as the env sums an episode).

    ``motion``: with a motion-command mode in ``core.model["motion"]`` (docs/physics.md §8.8),
    the targets ``(B, K, 6)`` [SI] in force from sim step ``j * params_every`` on (an env
    episode's ``core.state["motion"]["target"]`` at each agent step); needs ``params``.
    """
    if f_ac.ndim == 2:
        f_ac = np.broadcast_to(f_ac, (core.batch, *f_ac.shape))
        omega_ac = np.broadcast_to(omega_ac, (core.batch, *omega_ac.shape))
    B, N, _ = f_ac.shape
    if B != core.batch:
        raise ValueError(f"recordings have batch {B}, the core {core.batch}")
    sched = None if params is None else _schedule(params, B, N, params_every)
    targets = None
    if motion is not None:
        targets = np.asarray(motion, dtype=np.float64)
        if sched is None or targets.shape != (B, sched.shape[1], 6):
            raise ValueError(f"motion must have shape ({B}, K, 6) beside a params schedule of "
                             f"K rows; got {targets.shape}")
    if reset:
        core.reset()
    acc = FidelityAccumulator(B, core.thresholds)
    bank, rows, _ = bank_of(f_ac, omega_ac)
    trace = np.empty((B, N, TRACE_SIZE))
    in_force = np.empty((B, N, len(PARAM_NAMES)))
    every = N if sched is None else params_every
    interval = FidelityAccumulator(B, core.thresholds)
    for start in range(0, N, max(every, 1)):
        n = min(every, N - start)
        if sched is not None:
            core.set_params(sched[:, start // every])
        if targets is not None:
            core.state["motion"]["target"] = targets[:, start // every]
        in_force[:, start:start + n] = core.params[:, None]
        interval.reset()   # summed per interval and merged, as an env's episode is
        core.advance(bank, rows + start, np.full(B, n, dtype=np.int64), interval.sums, trace,
                     start)
        acc.merge(interval)

    def col(k: str) -> Array:
        return trace[:, :, TRACE[k]]

    def flag(k: str) -> NDArray[np.bool_]:
        return trace[:, :, TRACE[k].start] != 0.0

    return SimulationResult(
        t=np.arange(N, dtype=np.float64) * core.dt, pose=col("pose"), velocity=col("velocity"),
        legs=col("legs"),
        command=col("command"), limits_neg=col("limits_neg"), limits_pos=col("limits_pos"),
        margins=col("margins"), f_sim=col("f_sim"), omega_sim=col("omega_sim"),
        perceived_ac=col("perceived_ac"), perceived_sim=col("perceived_sim"),
        envelope_hit=flag("envelope_hit"), guard=flag("guard"), violation=flag("violation"),
        params=in_force, metrics=acc.summary())


__all__ = ["CoreStep", "MotionCueingCore", "SimulationResult", "STEP", "bank_of",
           "core_step_of", "simulate"]
