"""The batched physics core: one sim step of the whole signal chain (SPEC section 3).

    aircraft cues at the pilot station (f_ac, omega_ac)
      -> FSAA washout (washout.py) with the current parameters
      -> motion-base limiter, servo, integration (motion_base.py; SPMS emulation or FSAA)
      -> cab cues at the pilot's head (motion_base.CabCues)
      -> vestibular models on both aircraft and cab cues (perception.py)

Every array has a leading batch axis; a batch of one is the single environment, and the native
vector environment is the same object with a larger batch. :func:`simulate` runs whole
recordings through the core (the reference drive without any environment around it).

With the SPMS base the step is one compiled call, :func:`kernels.core_step`, which chains the
modules' own kernels (washout, base, cues, perception); the FSAA base goes module by module.

Perceived specific force is computed on f + (0, 0, g) [m/s², body axes], the deviation from an
upright 1 g: the vestibular models are linear, so the perceived *error* is the same either way,
but the false-cue and threshold tests need the cue without its static part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.config import PARAM_NAMES, SimConfig, WashoutParams
from washout_gym.envs.physics.jit import c64
from washout_gym.envs.physics.kernels import core_step
from washout_gym.envs.physics.metrics import FidelityAccumulator, FidelityMetrics
from washout_gym.envs.physics.motion_base import (
    BaseStep,
    CabCues,
    MotionBase,
    SPMSEmulationBase,
    make_base,
)
from washout_gym.envs.physics.perception import VestibularModel
from washout_gym.envs.physics.washout import FSAAWashout

Array = NDArray[np.float64]
Index = NDArray[np.bool_] | NDArray[np.intp] | None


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


class MotionCueingCore:
    """The chain of SPEC section 3 for ``batch`` independent members.

    Args:
        batch: number of members B.
        sim: the chain's configuration (base, limit method, stroke guard, dt, ...).
        params: initial washout parameters, a :class:`WashoutParams` or a ``(P,)``/``(B, P)``
            array in :data:`PARAM_NAMES` order.
    """

    def __init__(self, batch: int, sim: SimConfig, params: WashoutParams | Array) -> None:
        self.batch = batch
        self.sim = sim
        self.dt = sim.dt
        self.washout = FSAAWashout(batch, sim.dt, sim.g)
        self.base: MotionBase = make_base(batch, sim)
        self.cues = CabCues(batch, sim)
        self.perception_ac = VestibularModel(sim.perception, batch, sim.dt,
                                             remove_gravity=True, g=sim.g)
        self.perception_sim = VestibularModel(sim.perception, batch, sim.dt,
                                              remove_gravity=True, g=sim.g)
        self.thresholds = np.asarray(self.perception_ac.thresholds, dtype=np.float64)
        self.params = np.zeros((batch, len(PARAM_NAMES)))
        self._fixed_args: tuple | None = None
        self.set_params(params)

    def set_params(self, params: WashoutParams | Array) -> None:
        """New washout parameters for all members (filter states carry over)."""
        p = params.vector() if isinstance(params, WashoutParams) else np.asarray(params, float)
        self.params = np.broadcast_to(p, (self.batch, len(PARAM_NAMES))).copy()
        self.washout.set_params(self.params)

    def reset(self, idx: Index = None) -> None:
        """Return members ``idx`` (all if None) to neutral, at rest, with filters at zero."""
        self.washout.reset(idx)
        self.base.reset(idx)
        self.cues.reset(idx)
        self.perception_ac.reset(idx)
        self.perception_sim.reset(idx)

    def step(self, f_ac: Array, omega_ac: Array) -> CoreStep:
        """One sim step. f_ac ``(B, 3)`` [m/s², aircraft body axes, gravity included];
        omega_ac ``(B, 3)`` [rad/s, aircraft body axes]."""
        base = self.base
        if not isinstance(base, SPMSEmulationBase):
            return self._step_modules(f_ac, omega_ac)
        B = self.batch
        f, w = c64(f_ac), c64(omega_ac)
        if f.shape != (B, 3) or w.shape != (B, 3):
            raise ValueError(f"need f_ac ({B}, 3), omega_ac ({B}, 3); got {f.shape}, {w.shape}")
        try:  # the base's state arrays are the kernels' own outputs: C-contiguous float64
            cmd, perc_ac, out, done, sim_side = core_step(
                *self._kernel_args(), base.pose, base.velocity, base.command, base._l, f, w)
        except TypeError:  # state set from outside with another layout or dtype
            cmd, perc_ac, out, done, sim_side = core_step(
                *self._kernel_args(), c64(base.pose), c64(base.velocity), c64(base.command),
                c64(base._l), f, w)
        if done:
            margins, violation, f_sim, w_sim, perc_sim = sim_side
            bstep = base.finish(*out, checked=(margins, violation))
        else:  # the stroke guard scales some step back: finish module by module
            bstep = base.finish(*out)
            f_sim, w_sim = self.cues.step(bstep.pose, bstep.velocity, base.rotation)
            fs, ws = self.perception_sim.step(f_sim, w_sim)
            perc_sim = np.concatenate([fs, ws], axis=1)
        return CoreStep(bstep, cmd, f_sim, w_sim, perc_ac, perc_sim)

    def _kernel_args(self) -> tuple:
        """The leading arguments of :func:`kernels.core_step`: arrays that keep their identity
        (updated in place by the kernels, :meth:`set_params` and :meth:`reset`) and constants;
        built once."""
        if self._fixed_args is None:
            wo, cues, pa, ps = self.washout, self.cues, self.perception_ac, self.perception_sim
            base = self.base
            assert isinstance(base, SPMSEmulationBase)
            self._fixed_args = (wo._bank._coef, wo._bank._xu, wo._st, wo._k, wo.g, wo.dt,
                                *base.kernel_args(), base.guard_enabled, cues.prev_velocity,
                                cues.prev_rate, cues.head, *pa.kernel_args(),
                                *ps.kernel_args(), pa._g_vec, pa.remove_gravity)
        return self._fixed_args

    def _step_modules(self, f_ac: Array, omega_ac: Array) -> CoreStep:
        """:meth:`step` module by module (any base)."""
        cmd = self.washout.step(f_ac, omega_ac, self.base.pose)
        bstep = self.base.step(cmd.velocity)
        f_sim, w_sim = self.cues.step(bstep.pose, bstep.velocity, self.base.rotation)
        fa, wa = self.perception_ac.step(f_ac, omega_ac)
        fs, ws = self.perception_sim.step(f_sim, w_sim)
        return CoreStep(bstep, cmd.velocity, f_sim, w_sim,
                        np.concatenate([fa, wa], axis=1), np.concatenate([fs, ws], axis=1))


@dataclass(frozen=True)
class SimulationResult:
    """Time histories of :func:`simulate` (python-control style), ``(B, N, ...)``.

    t ``(N,)`` [s]; pose, velocity ``(B, N, 6)`` (S frame); legs ``(B, N, 6)`` [m];
    f_sim, omega_sim ``(B, N, 3)``; perceived_ac, perceived_sim ``(B, N, 6)``;
    envelope_hit, guard, violation ``(B, N)``; metrics over the whole run.
    """

    t: Array
    pose: Array
    velocity: Array
    legs: Array
    f_sim: Array
    omega_sim: Array
    perceived_ac: Array
    perceived_sim: Array
    envelope_hit: NDArray[np.bool_]
    guard: NDArray[np.bool_]
    violation: NDArray[np.bool_]
    metrics: FidelityMetrics


def simulate(core: MotionCueingCore, f_ac: Array, omega_ac: Array,
             reset: bool = True, params: Array | None = None) -> SimulationResult:
    """Run recordings through the core. f_ac, omega_ac: ``(B, N, 3)`` or ``(N, 3)`` sampled at
    ``core.dt`` (aircraft body axes, pilot station).

    ``params``: the washout parameters per sim step, ``(B, N, P)`` in :data:`PARAM_NAMES`
    order (a schedule, e.g. an agent's decisions held over their intervals); they are set with
    :meth:`MotionCueingCore.set_params` before each sim step at which they change. None: the
    core's parameters as they are, for the whole run."""
    if f_ac.ndim == 2:
        f_ac = np.broadcast_to(f_ac, (core.batch, *f_ac.shape))
        omega_ac = np.broadcast_to(omega_ac, (core.batch, *omega_ac.shape))
    B, N, _ = f_ac.shape
    if B != core.batch:
        raise ValueError(f"recordings have batch {B}, the core {core.batch}")
    if params is not None and params.shape != (B, N, len(PARAM_NAMES)):
        raise ValueError(f"params must have shape ({B}, {N}, {len(PARAM_NAMES)}), got "
                         f"{params.shape}")
    if reset:
        core.reset()
    acc = FidelityAccumulator(B, core.thresholds)
    out = {k: np.empty((B, N, n)) for k, n in (("pose", 6), ("velocity", 6), ("legs", 6),
                                                ("f_sim", 3), ("omega_sim", 3),
                                                ("perceived_ac", 6), ("perceived_sim", 6))}
    flags = {k: np.empty((B, N), dtype=bool) for k in ("envelope_hit", "guard", "violation")}
    for k in range(N):
        if params is not None and (k == 0 or not np.array_equal(params[:, k],
                                                                params[:, k - 1])):
            core.set_params(params[:, k])
        s = core.step(f_ac[:, k], omega_ac[:, k])
        b = s.base
        acc.update(s.perceived_ac, s.perceived_sim, b.envelope_hit, b.guard, b.violation,
                   b.margins.min(axis=1))
        out["pose"][:, k] = b.pose
        out["velocity"][:, k] = b.velocity
        out["legs"][:, k] = b.legs
        out["f_sim"][:, k] = s.f_sim
        out["omega_sim"][:, k] = s.omega_sim
        out["perceived_ac"][:, k] = s.perceived_ac
        out["perceived_sim"][:, k] = s.perceived_sim
        flags["envelope_hit"][:, k] = b.envelope_hit
        flags["guard"][:, k] = b.guard
        flags["violation"][:, k] = b.violation
    return SimulationResult(t=np.arange(N) * core.dt, metrics=acc.summary(),
                            **out, **flags)  # type: ignore[arg-type]
