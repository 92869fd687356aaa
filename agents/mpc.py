"""Model-predictive cueing (MPC) on the same motion base (docs/physics.md §9.7).

At every decision the controller plans the cab's commanded accelerations over a horizon so
that what the pilot would perceive in the cab (the canal and otolith models of docs/physics.md
§6, on the cab's cues at the pilot's head) follows what they would perceive in the aircraft,
threshold-normalised as the evaluation scores it, plus small penalties on cab motion, inside
the motion base's limits; it applies the first block and plans again at the next decision
(receding horizon). The plan flies through the env's ``direct`` motion-command mode
(docs/physics.md §8.8): the same SPMS emulation, limiter and stroke guard as every agent.

Two kinds:

- ``mpc_preview`` (an UPPER BOUND, non-causal): the aircraft cue over the horizon is known
  (read from the scenario ahead of time);
- ``mpc`` (causal): the aircraft cue over the horizon is predicted from the present sample
  only, held (``prediction: hold``) or decaying toward the upright 1 g and zero rate with time
  constant ``decay_time_s`` (``prediction: decay``, the default); or from the cue's recent
  past by a forecast learned on the training split (``prediction: learned``, the file
  ``forecaster`` of :mod:`washout_gym.agents.forecast`, docs/physics.md §9.8).

The prediction model (:class:`CueingModel`) is the chain of docs/physics.md §3 from the
direct command on, at the sim step: the command integrates the acceleration, the servo's
first-order velocity loop (its exact ZOH coefficient), the pose, the cab cues at the pilot's
head (specific force through the cab's attitude, gravity included, and body rate) linearised
about the pose at the start of the solve, and the env's own discrete vestibular models (the
same Tustin coefficients and states as the env's). The cab's state and the perception models'
states are read from the env at each decision (:meth:`MPCAgent.attach`): what a simulator's
motion computer has. The QP (OSQP, warm-started) is condensed: the variables are the
accelerations of the blocks of the horizon.

Settings are data (:class:`MPCSettings`; ``mpc:PATH`` reads a YAML file of them, strict).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from washout_gym.agents.base import Agent
from washout_gym.agents.forecast import (
    AdaptiveSettings,
    CueForecaster,
    adaptive_knots,
    adaptive_reach,
)
from washout_gym.envs.config.env import EnvConfig
from washout_gym.envs.util.errors import CheckpointError, ConfigError

Array = NDArray[np.float64]

PREDICTIONS = ("preview", "hold", "decay", "learned", "adaptive")
"""How the aircraft cue over the horizon is known: ``preview`` (the scenario's own future:
non-causal, an upper bound), ``hold`` (the present sample held), ``decay`` (the present sample
decaying toward upright 1 g and zero rate), ``learned`` (a linear forecast from the cue's
recent past, fitted on the training split: :mod:`washout_gym.agents.forecast`), ``adaptive``
(that forecast, an autoregressive model fitted to the flight's own past and the decaying
present sample, weighted per channel by how well each forecast the last seconds)."""

LEARNED_PREDICTIONS = ("learned", "adaptive")
"""The predictions that read a forecaster file."""

# the prediction model's state z: pose p, servo velocity v, command c (S frame; Euler angles),
# the otolith bank (3 channels x (x0, x1, previous input)), the canal bank (3 x (x0, x1, x2,
# previous input)), and a constant 1 (the linearisation's affine terms)
_P, _V, _C, _OTO, _CAN, _ONE, _NZ = 0, 6, 12, 18, 27, 39, 40
_NU = 6
_NY = 24   # outputs: perceived (6), pose (6), command (6), servo velocity (6)


@dataclass(frozen=True)
class MPCSettings:
    """The controller's settings (SI; module docstring).

    horizon_s: the planning horizon [s]. fine_s: the first part of it planned at one block a
    decision interval [s]; the rest in blocks of ``coarse_block_s`` [s] (move blocking).
    cost_every: sim steps between the cost's samples (a divisor of the decision interval's).
    prediction: :data:`PREDICTIONS` (``mpc_preview`` always ``preview``). decay_time_s: the
    ``decay`` prediction's time constant [s]. forecaster: the ``learned`` prediction's
    forecaster file (``washout-gym fit-forecast``; in a settings file relative to its folder;
    canonical here: ``pkg:NAME`` or absolute), empty for the others; ``adaptive`` also uses it.
    ar_order, ar_window_s, ar_ridge, combine_window_s: ``adaptive``'s online part
    (:class:`~washout_gym.agents.forecast.AdaptiveSettings`; its decay expert's time constant
    is ``decay_time_s``). channel_weights: the
    perceived-error weights (fx, fy, fz, p, q, r) [-], on the threshold-normalised error as in
    the evaluation.
    w_accel, w_velocity, w_position, w_angle: penalties on the commanded acceleration,
    velocity, translational position and angle, each normalised by the base's limit, per
    second of horizon [-]. w_terminal: on the translational position and the command velocity
    at the horizon's end (normalised) [-]. leg_margin_m: standoff from the stroke ends of the
    linearised leg constraints [m]; position_margin: from the position limits, as a fraction of
    them [-]. eps_abs, eps_rel, max_iter: OSQP's tolerances and iteration cap.
    """

    horizon_s: float = 3.0
    fine_s: float = 1.0
    coarse_block_s: float = 0.5
    cost_every: int = 5
    prediction: str = "decay"
    decay_time_s: float = 1.0
    forecaster: str = ""
    ar_order: int = 8
    ar_window_s: float = 20.0
    ar_ridge: float = 1e-3
    combine_window_s: float = 3.0
    channel_weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    w_accel: float = 1e-3
    w_velocity: float = 1e-3
    w_position: float = 1e-2
    w_angle: float = 0.0
    w_terminal: float = 0.1
    leg_margin_m: float = 0.05
    position_margin: float = 0.03
    eps_abs: float = 1e-4
    eps_rel: float = 1e-4
    max_iter: int = 2000

    @classmethod
    def read(cls, path: str | Path) -> MPCSettings:
        """Settings from a YAML file of these keys (all optional), read strictly."""
        from washout_gym.envs.config.reader import Reader, load_yaml

        return cls.from_reader(Reader(*load_yaml(path)))

    @classmethod
    def from_reader(cls, r: Any) -> MPCSettings:
        """Settings from a strict :class:`~washout_gym.envs.config.reader.Reader` of a mapping
        of these keys (all optional; a file's, or a mapping inside another config's)."""
        src = r.source
        d = cls()
        r.str("description", default="")
        out = cls(
            horizon_s=r.float("horizon_s", 0.1, 30.0, default=d.horizon_s),
            fine_s=r.float("fine_s", 0.0, 30.0, default=d.fine_s),
            coarse_block_s=r.float("coarse_block_s", 0.01, 10.0, default=d.coarse_block_s),
            cost_every=r.int("cost_every", 1, 100, default=d.cost_every),
            prediction=r.choice("prediction", PREDICTIONS, default=d.prediction),
            decay_time_s=r.float("decay_time_s", 0.0, 1e3, lo_open=True,
                                 default=d.decay_time_s),
            forecaster=(r.path("forecaster", what="forecaster file") if r.has("forecaster")
                        else ""),
            ar_order=r.int("ar_order", 1, 50, default=d.ar_order),
            ar_window_s=r.float("ar_window_s", 0.0, 1e4, lo_open=True, default=d.ar_window_s),
            ar_ridge=r.float("ar_ridge", 0.0, 1e6, lo_open=True, default=d.ar_ridge),
            combine_window_s=r.float("combine_window_s", 0.0, 1e3, lo_open=True,
                                     default=d.combine_window_s),
            channel_weights=r.vector("channel_weights", 6, 0.0, default=d.channel_weights),
            w_accel=r.float("w_accel", 0.0, default=d.w_accel),
            w_velocity=r.float("w_velocity", 0.0, default=d.w_velocity),
            w_position=r.float("w_position", 0.0, default=d.w_position),
            w_angle=r.float("w_angle", 0.0, default=d.w_angle),
            w_terminal=r.float("w_terminal", 0.0, default=d.w_terminal),
            leg_margin_m=r.float("leg_margin_m", 0.0, 1.0, default=d.leg_margin_m),
            position_margin=r.float("position_margin", 0.0, 0.5, default=d.position_margin),
            eps_abs=r.float("eps_abs", 0.0, 1.0, lo_open=True, default=d.eps_abs),
            eps_rel=r.float("eps_rel", 0.0, 1.0, lo_open=True, default=d.eps_rel),
            max_iter=r.int("max_iter", 10, 10**6, default=d.max_iter))
        r.finish()
        if (out.prediction in LEARNED_PREDICTIONS) != bool(out.forecaster):
            raise ConfigError(f"{src}: key 'forecaster' (a forecaster file of `washout-gym "
                              f"fit-forecast`) is needed by prediction: learned or adaptive "
                              f"and only by them; prediction is {out.prediction!r}")
        if out.fine_s > out.horizon_s:
            raise ConfigError(f"{src}: key 'fine_s': {out.fine_s:g} s is longer than "
                              f"horizon_s = {out.horizon_s:g} s")
        return out


def blocks_of(s: MPCSettings, decision_steps: int, dt: float) -> NDArray[np.int64]:
    """The horizon's blocks as sim-step boundaries ``(n_blocks + 1,)`` from 0: one decision
    interval each up to ``fine_s``, then ``coarse_block_s`` (rounded to whole decision
    intervals, at least one), up to ``horizon_s`` (rounded up to a whole block)."""
    if decision_steps % s.cost_every:
        raise ConfigError(f"MPC setting cost_every = {s.cost_every} must divide the decision "
                          f"interval's {decision_steps} sim steps")
    n_dec = max(1, int(round(s.horizon_s / (decision_steps * dt))))
    n_fine = min(n_dec, max(1, int(round(s.fine_s / (decision_steps * dt)))))
    coarse = max(1, int(round(s.coarse_block_s / (decision_steps * dt))))
    sizes = [1] * n_fine
    left = n_dec - n_fine
    while left > 0:
        sizes.append(coarse)
        left -= coarse
    return np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64) * decision_steps


def _filter_rows(coef: Array, ch: int, order: int) -> tuple[Array, Array, Array, float]:
    """One channel of a :class:`~washout_gym.envs.physics.filters.FilterBank`'s coefficients
    ``(n² + 2n + 1, C)``: M ``(n, n)``, N ``(n,)``, c ``(n,)``, d."""
    n = order
    M = coef[:n * n, ch].reshape(n, n)
    return M, coef[n * n:n * n + n, ch], coef[n * n + n:n * n + 2 * n, ch], \
        float(coef[n * n + 2 * n, ch])


class CueingModel:
    """The linear prediction model of one env's chain (module docstring), at its sim step.

    Args:
        batch: the env's :class:`~washout_gym.envs.episodes.EpisodeBatch` (its core's
            constants: servo, head, g, dt, perception coefficients and thresholds, limits).
    """

    def __init__(self, batch: Any) -> None:
        core = batch.core
        self.dt = float(core.dt)
        self.g = float(core.sim.g)
        base = core.base
        self.alpha = float(base.servo_alpha)
        self.head = np.asarray(core.cues.head, dtype=np.float64)
        self.thr = np.asarray(core.thresholds, dtype=np.float64)
        self.p_l, self.v_l, self.a_l = (np.asarray(x, dtype=np.float64)
                                        for x in (base.p_l, base.v_l, base.a_l))
        self.spms = bool(base.model["spms"][0])
        self.hexapod = base.hexapod
        per = core.model["perception"][0]
        self.oto = [_filter_rows(per["oto_coef"], i, 2) for i in range(3)]
        self.can = [_filter_rows(per["can_coef"], i, 3) for i in range(3)]
        self.aircraft_A, self.aircraft_B, self.aircraft_C = self._aircraft_model()

    # -- the aircraft side: the perception models alone, input (f + g e_z, omega) ------------
    def _aircraft_model(self) -> tuple[Array, Array, Array]:
        """``(A, B, C)`` of the perception models on the aircraft's cue (21 states: the otolith
        and canal banks of :data:`_OTO`, :data:`_CAN` shifted to 0), ``z_n = A z_{n-1} + B w_n``,
        ``y_n = C z_n``."""
        A, B, C = np.zeros((21, 21)), np.zeros((21, 6)), np.zeros((6, 21))
        for i, (M, N, c, d) in enumerate(self.oto):
            x = 3 * i
            A[x:x + 2, x:x + 2] = M
            A[x:x + 2, x + 2] = N
            B[x:x + 2, i] = N
            B[x + 2, i] = 1.0
            C[i, x:x + 2], C[i, x + 2] = c, d
        for i, (M, N, c, d) in enumerate(self.can):
            x = 9 + 4 * i
            A[x:x + 3, x:x + 3] = M
            A[x:x + 3, x + 3] = N
            B[x:x + 3, 3 + i] = N
            B[x + 3, 3 + i] = 1.0
            C[3 + i, x:x + 3], C[3 + i, x + 3] = c, d
        return A, B, C

    # -- the cab side, linearised about a pose ----------------------------------------------
    def cab_model(self, pose: Array, rotation: Array) -> tuple[Array, Array, Array]:
        """``(A (40, 40), B (40, 6), C (24, 40))`` of the cab side, linearised about ``pose``
        (its rotation T ``(3, 3)``, moving -> fixed): ``z_n = A z_{n-1} + B u_n``, outputs
        ``y_n = C z_n`` = (perceived cab cue (6), pose (6), command (6), servo velocity (6))."""
        dt, a = self.dt, self.alpha
        nz = _NZ + _NU
        # each quantity as a row over [z_{n-1} (40), u_n (6)]
        c_n = np.zeros((6, nz))
        v_n = np.zeros((6, nz))
        p_n = np.zeros((6, nz))
        for i in range(6):
            c_n[i, _C + i], c_n[i, _NZ + i] = 1.0, dt
            v_n[i, _V + i], v_n[i, _C + i], v_n[i, _NZ + i] = 1.0 - a, a, a * dt
            p_n[i] = v_n[i] * dt
            p_n[i, _P + i] += 1.0
        acc = v_n.copy()                                    # (v_n - v_{n-1}) / dt
        for i in range(6):
            acc[i, _V + i] -= 1.0
        acc /= dt
        phi, theta = pose[3], pose[4]
        cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
        E = np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])  # rates
        g = self.g
        f_rest = np.array([g * st, -g * sf * ct, -g * cf * ct])
        J = np.array([[0.0, g * ct], [-g * cf * ct, g * sf * st], [g * sf * ct, g * cf * st]])
        flip = np.diag([1.0, 1.0, -1.0])                  # S (z up) -> fixed frame (z down)
        r = self.head
        rx = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        w_n = E @ v_n[3:6]
        alpha_n = E @ acc[3:6]
        f_n = J @ (p_n[3:5]) + rotation.T @ flip @ acc[0:3] - rx @ alpha_n
        f_n[:, _ONE] += f_rest - J @ pose[3:5] + np.array([0.0, 0.0, g])  # f + g e_z
        rows = np.zeros((_NZ, nz))
        rows[_P:_P + 6], rows[_V:_V + 6], rows[_C:_C + 6] = p_n, v_n, c_n
        Cy = np.zeros((_NY, _NZ))
        for i, (M, N, c, d) in enumerate(self.oto):
            x = _OTO + 3 * i
            s = f_n[i].copy()
            s_prev = np.zeros(nz)
            s_prev[x + 2] = 1.0
            rows[x:x + 2] = M @ _sel(x, 2, nz) + np.outer(N, s + s_prev)
            rows[x + 2] = s
            Cy[i, x:x + 2], Cy[i, x + 2] = c, d
        for i, (M, N, c, d) in enumerate(self.can):
            x = _CAN + 4 * i
            s = w_n[i].copy()
            s_prev = np.zeros(nz)
            s_prev[x + 3] = 1.0
            rows[x:x + 3] = M @ _sel(x, 3, nz) + np.outer(N, s + s_prev)
            rows[x + 3] = s
            Cy[3 + i, x:x + 3], Cy[3 + i, x + 3] = c, d
        rows[_ONE, _ONE] = 1.0
        for i in range(6):
            Cy[6 + i, _P + i] = 1.0
            Cy[12 + i, _C + i] = 1.0
            Cy[18 + i, _V + i] = 1.0
        return rows[:, :_NZ], rows[:, _NZ:], Cy

    def leg_jacobian(self, pose: Array) -> tuple[Array, Array]:
        """Leg lengths ``(6,)`` [m] at ``pose`` and their Jacobian ``(6, 6)`` [m per m or rad]
        (central differences, 1e-6)."""
        h = 1e-6
        poses = np.repeat(pose[None], 13, axis=0)
        for j in range(6):
            poses[1 + 2 * j, j] += h
            poses[2 + 2 * j, j] -= h
        L = self.hexapod.leg_lengths(poses)
        jac = np.stack([(L[1 + 2 * j] - L[2 + 2 * j]) / (2 * h) for j in range(6)], axis=1)
        return L[0], jac


def _csc_index(pattern: Any) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """``(rows, cols)`` of a CSC matrix's stored entries, in its storage order."""
    cols = np.repeat(np.arange(pattern.shape[1]), np.diff(pattern.indptr))
    return pattern.indices.astype(np.intp), cols.astype(np.intp)


def _with_pattern(data: Array, pattern: Any) -> Any:
    """A CSC matrix of ``pattern``'s shape and stored entries with the values ``data`` (in
    its storage order; explicit zeros kept, so that the pattern is fixed)."""
    import scipy.sparse as sp

    return sp.csc_matrix((data, pattern.indices, pattern.indptr), shape=pattern.shape)


def _sel(x: int, n: int, width: int) -> Array:
    """``(n, width)`` selector of columns ``x .. x + n - 1``."""
    out = np.zeros((n, width))
    out[np.arange(n), x + np.arange(n)] = 1.0
    return out


class CueingMPC:
    """The receding-horizon QP of one batch member (module docstring).

    Args:
        model: the env's :class:`CueingModel`. settings: :class:`MPCSettings`.
        decision_steps: sim steps per decision.
    """

    def __init__(self, model: CueingModel, settings: MPCSettings, decision_steps: int,
                 shared: CueingMPC | None = None) -> None:
        self.m, self.s = model, settings
        self.sub = decision_steps
        self.bounds = blocks_of(settings, decision_steps, model.dt)
        self.n_blocks = len(self.bounds) - 1
        self.every = settings.cost_every
        self.n_samples = int(self.bounds[-1] // self.every)
        self.n_steps = int(self.bounds[-1])
        self.n_var = self.n_blocks * _NU
        self.ac_free: Array
        self.ac_conv: Array
        self._p_idx: tuple[NDArray[np.intp], NDArray[np.intp]]
        self._a_idx: tuple[NDArray[np.intp], NDArray[np.intp]]
        self._p_pat: Any
        self._a_pat: Any
        if shared is None:
            self._aircraft_matrices()
            self._patterns()
        else:                                      # the same constants: shared, not copied
            self.ac_free, self.ac_conv = shared.ac_free, shared.ac_conv
            self._p_idx, self._a_idx, self._p_pat, self._a_pat = (
                shared._p_idx, shared._a_idx, shared._p_pat, shared._a_pat)
        self.solver: Any = None
        self.last_x: Array | None = None
        self.solve_times: list[float] = []
        self.decision_times: list[float] = []
        self.decision_cpu: list[float] = []
        self.fallbacks = 0
        self.inaccurate = 0

    def _patterns(self) -> None:
        """The QP matrices' fixed sparsity patterns (so OSQP can be updated, not set up again):
        P the upper triangle; A the box rows (identity) and, per constraint row at the end of
        block i, the variables of blocks 0 .. i (the plan is causal)."""
        import scipy.sparse as sp

        n = self.n_var
        self._p_pat = sp.csc_matrix(np.triu(np.ones((n, n))))
        self._p_idx = _csc_index(self._p_pat)
        per_block = 18 if self.m.spms else 12
        mask = [np.eye(n)]
        causal = np.zeros((self.n_blocks, n))
        for i in range(self.n_blocks):
            causal[i, :(i + 1) * _NU] = 1.0
        for _ in range(per_block // 6):
            mask.append(np.repeat(causal, 6, axis=0))
        self._a_pat = sp.csc_matrix(np.vstack(mask))
        self._a_idx = _csc_index(self._a_pat)

    # -- the aircraft's perceived cue over the horizon ----------------------------------------
    def _aircraft_matrices(self) -> None:
        """Free response ``(S, 6, 21)`` and convolution ``(S, 6, n_steps, 6)`` of the aircraft
        perception at the cost's samples (sim step ``k * every``)."""
        A, B, C = self.m.aircraft_A, self.m.aircraft_B, self.m.aircraft_C
        S, n = self.n_samples, self.n_steps
        imp = np.empty((n, 6, 6))                 # C A^j B
        Ak = np.eye(21)
        powers = np.empty((n + 1, 21, 21))
        for j in range(n + 1):
            powers[j] = Ak
            Ak = A @ Ak
        for j in range(n):
            imp[j] = C @ powers[j] @ B
        self.ac_free = np.stack([C @ powers[(k + 1) * self.every] for k in range(S)])
        conv = np.zeros((S, 6, n, 6))
        for k in range(S):
            t = (k + 1) * self.every            # y_t = sum_{j=1..t} C A^{t-j} B w_j
            for j in range(1, t + 1):
                conv[k, :, j - 1, :] = imp[t - j]
        self.ac_conv = conv

    def aircraft_perceived(self, z_ac: Array, w: Array) -> Array:
        """``(S, 6)`` the aircraft's perceived cue at the samples from the perception state
        ``z_ac`` ``(21,)`` under the cue ``w`` ``(n_steps, 6)`` (f + g e_z [m/s²], omega
        [rad/s])."""
        S = self.n_samples
        return self.ac_free @ z_ac + (self.ac_conv.reshape(S * 6, -1) @ w.ravel()).reshape(S, 6)

    # -- one solve ------------------------------------------------------------------------------
    def plan(self, z0: Array, pose: Array, rotation: Array, y_ac: Array) -> Array:
        """The accelerations of the first block ``(6,)`` [m/s², rad/s²; S frame, Euler] for
        the cab state ``z0`` ``(40,)`` at ``pose`` (rotation ``(3, 3)``) and the aircraft's
        perceived cue at the samples ``y_ac`` ``(S, 6)``."""
        import osqp

        m, s = self.m, self.s
        A, B, C = m.cab_model(pose, rotation)
        e = self.every
        Ae = np.linalg.matrix_power(A, e)
        Be = np.zeros_like(B)
        Aj = np.eye(_NZ)
        for _ in range(e):
            Be += Aj @ B
            Aj = A @ Aj
        S = self.n_samples
        free = np.empty((S + 1, _NY))
        step = np.zeros((S + 1, _NY, _NU))        # response at sample k to a unit step
        z, zs = z0.copy(), np.zeros((_NZ, _NU))
        free[0] = C @ z
        for k in range(1, S + 1):
            z = Ae @ z
            zs = Ae @ zs + Be
            free[k] = C @ z
            step[k] = C @ zs
        # G[k, :, i, :]: the outputs at sample k (1..S) per unit acceleration in block i
        ks = np.arange(1, S + 1)
        G = np.zeros((S, _NY, self.n_blocks, _NU))
        for i in range(self.n_blocks):
            a0, a1 = self.bounds[i] // e, self.bounds[i + 1] // e
            on = np.clip(ks - a0, 0, S)
            off = np.clip(ks - a1, 0, S)
            G[:, :, i, :] = step[on] - step[off]
        G3 = G.reshape(S, _NY, self.n_var)
        Y0 = free[1:]
        # cost weights per sample and output
        thr = m.thr
        W = np.zeros(_NY)
        W[:6] = np.asarray(s.channel_weights) / thr ** 2
        W[6:9] = s.w_position / m.p_l[:3] ** 2
        W[9:12] = s.w_angle / m.p_l[3:] ** 2
        W[12:18] = s.w_velocity / m.v_l ** 2
        Wk = np.broadcast_to(W / S, (S, _NY)).copy()
        Wk[-1, 6:9] += s.w_terminal / m.p_l[:3] ** 2
        Wk[-1, 12:18] += s.w_terminal / m.v_l ** 2
        target = np.zeros((S, _NY))
        target[:, :6] = y_ac
        r = Y0 - target
        G2 = G3.reshape(S * _NY, self.n_var)
        Gw = G2 * Wk.reshape(-1, 1)
        P = Gw.T @ G2
        q = Gw.T @ r.ravel()
        dur = np.diff(self.bounds) / self.bounds[-1]
        ru = (s.w_accel * np.repeat(dur, _NU) / np.tile(m.a_l, self.n_blocks) ** 2)
        P[np.diag_indices(self.n_var)] += ru
        P = 0.5 * (P + P.T)
        # constraints at the block ends: command velocity, pose, legs; and the box on u
        ends = (self.bounds[1:] // e) - 1          # sample rows (0-based) of the block ends
        vb = m.v_l * (1.0 - 1e-3)
        pb = m.p_l * (1.0 - s.position_margin)
        rows, lo, hi = [np.eye(self.n_var)], [-np.tile(m.a_l, self.n_blocks) * (1 - 1e-3)], \
            [np.tile(m.a_l, self.n_blocks) * (1 - 1e-3)]
        Gc, Gp = G3[ends, 12:18], G3[ends, 6:12]
        Yc, Yp = Y0[ends, 12:18], Y0[ends, 6:12]
        rows += [Gc.reshape(-1, self.n_var), Gp.reshape(-1, self.n_var)]
        lo += [(-vb - Yc).ravel(), (-pb - Yp).ravel()]
        hi += [(vb - Yc).ravel(), (pb - Yp).ravel()]
        if m.spms:
            L0, J = m.leg_jacobian(pose)
            hx = m.hexapod
            Gl = np.einsum("lj,kjv->klv", J, Gp)
            Yl = L0 + (Yp - pose) @ J.T
            rows.append(Gl.reshape(-1, self.n_var))
            lo.append((hx.leg_min + s.leg_margin_m - Yl).ravel())
            hi.append((hx.leg_max - s.leg_margin_m - Yl).ravel())
        Acon = np.vstack(rows)
        lo_v, hi_v = np.concatenate(lo), np.concatenate(hi)
        lo_v = np.minimum(lo_v, hi_v)   # a row the linearised start already violates: its edge
        p_data = P[self._p_idx]
        a_data = Acon[self._a_idx]
        t0 = time.perf_counter()
        if self.solver is None:
            self.solver = osqp.OSQP()
            self.solver.setup(_with_pattern(p_data, self._p_pat), q,
                              _with_pattern(a_data, self._a_pat), lo_v, hi_v, verbose=False,
                              warm_starting=True, eps_abs=s.eps_abs, eps_rel=s.eps_rel,
                              max_iter=s.max_iter, polishing=False, adaptive_rho=True)
        else:
            self.solver.update(q=q, l=lo_v, u=hi_v, Px=p_data, Ax=a_data)
        if self.last_x is not None:
            self.solver.warm_start(x=self.last_x)
        res = self.solver.solve(raise_error=False)
        self.solve_times.append(time.perf_counter() - t0)
        status = int(res.info.status_val)
        ok = status in (1, 2, 7) and np.all(np.isfinite(res.x))
        self.inaccurate += int(ok and status != 1)
        if not ok:
            self.fallbacks += 1
            self.last_x = None
            c = z0[_C:_C + 6]                      # brake the command toward rest
            return np.clip(-c / (self.sub * m.dt), -m.a_l, m.a_l)
        self.last_x = np.asarray(res.x)
        return np.clip(self.last_x[:_NU], -m.a_l, m.a_l)

    def reset(self) -> None:
        """Forget the warm start (a new episode)."""
        self.last_x = None


class MPCAgent(Agent):
    """Model-predictive cueing through the env's ``direct`` motion-command mode (module
    docstring). ``preview``: the non-causal upper bound (kind ``mpc_preview``), else the
    causal controller (kind ``mpc``)."""

    def __init__(self, name: str | None = None, settings: MPCSettings | None = None,
                 preview: bool = False) -> None:
        self.kind = "mpc_preview" if preview else "mpc"
        super().__init__(name or self.kind)
        s = settings or MPCSettings()
        if preview and s.prediction != "preview":
            s = MPCSettings(**{**asdict(s), "prediction": "preview"})
        if not preview and s.prediction == "preview":
            raise ConfigError("the causal 'mpc' agent cannot use prediction: preview (that is "
                              "the 'mpc_preview' upper bound)")
        if (s.prediction in LEARNED_PREDICTIONS) != bool(s.forecaster):
            raise ConfigError(f"MPC settings: forecaster {s.forecaster!r} goes with "
                              f"prediction: learned or adaptive only (prediction is "
                              f"{s.prediction!r})")
        self.forecaster: CueForecaster | None = None
        self.adaptive = AdaptiveSettings(s.ar_order, s.ar_window_s, s.ar_ridge,
                                         s.combine_window_s, s.decay_time_s)
        if s.prediction in LEARNED_PREDICTIONS:
            from washout_gym.envs.config.paths import resolve_path

            self.forecaster = CueForecaster.load(
                resolve_path(s.forecaster, what="forecaster file", error=CheckpointError))
        self.settings = s
        self.preview = preview
        self._batch: Any = None
        self._plans: list[CueingMPC] = []
        self._finished: NDArray[np.bool_] = np.zeros(0, dtype=bool)

    def env_overrides(self, base: EnvConfig) -> dict[str, Any]:
        """The direct motion-command mode (the plan's accelerations, at the base's limits)."""
        return {"motion_command": {"mode": "direct"}}

    def bind(self, cfg: EnvConfig) -> None:
        """Check the env takes direct motion commands with the default scale."""
        if cfg.motion.mode != "direct" or cfg.motion.accel_scale is not None:
            raise CheckpointError(f"agent {self.name!r} flies through the direct "
                                  f"motion-command mode with the base's acceleration limits "
                                  f"as scale; the env {cfg.name!r} has mode "
                                  f"{cfg.motion.mode!r}")
        self.n_actions = cfg.action_size

    def attach(self, batch: Any) -> None:
        """Read the cab's and the perception models' states, and the aircraft cue, from the
        env's :class:`~washout_gym.envs.episodes.EpisodeBatch` at each decision."""
        fc = self.forecaster
        if fc is not None and abs(fc.dt - float(batch.core.dt)) > 1e-12 * fc.dt:
            raise CheckpointError(f"agent {self.name!r}: its forecaster counts in sim steps of "
                                  f"{fc.dt:g} s; the env's sim step is "
                                  f"{float(batch.core.dt):g} s (fit it again for that env)")
        self._batch = batch
        model = CueingModel(batch)
        first = CueingMPC(model, self.settings, batch.substeps)
        self._plans = [first] + [CueingMPC(model, self.settings, batch.substeps, first)
                                 for _ in range(batch.batch - 1)]
        self._finished = np.zeros(batch.batch, dtype=bool)

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], Any]:
        """SB3's ``predict`` (see :class:`Agent`); ``episode_start`` marks the members whose
        episode starts (then their warm start is dropped); without it, a member starts when
        its env has taken no step yet."""
        if self._batch is None:
            raise RuntimeError(f"{self.kind}: call attach(env.batch) before predict()")
        b = self._batch
        starts = (np.asarray(episode_start, dtype=bool) if episode_start is not None
                  else b.t_agent == 0)
        for i in np.flatnonzero(starts):
            self._plans[i].reset()
            self._finished[i] = False
        return super().predict(obs, state, episode_start, deterministic)

    def _act(self, obs: NDArray[np.float32], deterministic: bool) -> NDArray[np.float32]:
        from threadpoolctl import threadpool_limits

        # the solves are small dense products: BLAS threads only contend (10-20x slower on
        # a busy machine), so one thread, as the real-time figure assumes
        with threadpool_limits(1, user_api="blas"):
            return self._plan_all()

    def _plan_all(self) -> NDArray[np.float32]:
        b = self._batch
        out = np.zeros((b.batch, _NU), dtype=np.float32)
        st, cs = b.state, b.core.state
        data = b.bank.data
        for i in range(b.batch):
            if self._finished[i] or st["t_agent"][i] >= st["horizon"][i]:
                self._finished[i] = True
                continue
            t0, c0 = time.perf_counter(), time.process_time()
            plan = self._plans[i]
            r = cs[i]
            base = r["base"]
            z0 = np.zeros(_NZ)
            z0[_P:_P + 6], z0[_V:_V + 6], z0[_C:_C + 6] = base["pose"], base["velocity"], \
                base["command"]
            z0[_OTO:_OTO + 9] = r["perception_sim"]["oto_xu"].T.ravel()
            z0[_CAN:_CAN + 12] = r["perception_sim"]["can_xu"].T.ravel()
            z0[_ONE] = 1.0
            z_ac = np.concatenate([r["perception_ac"]["oto_xu"].T.ravel(),
                                   r["perception_ac"]["can_xu"].T.ravel()])
            w = self._aircraft_cue(data, int(st["start"][i]), int(st["k"][i]),
                                   int(st["length"][i]), plan.n_steps)
            y_ac = plan.aircraft_perceived(z_ac, w)
            u = plan.plan(z0, np.asarray(base["pose"]), np.asarray(base["rotation"]), y_ac)
            out[i] = (u / plan.m.a_l).astype(np.float32)
            plan.decision_times.append(time.perf_counter() - t0)
            plan.decision_cpu.append(time.process_time() - c0)
        return out

    def _aircraft_cue(self, data: Array, start: int, k: int, length: int, n: int) -> Array:
        """``(n, 6)`` the aircraft cue (f + g e_z [m/s²], omega [rad/s]) over the next ``n``
        sim steps as this controller knows it: the scenario's (preview; a member past its end
        holds the last sample, as the env does), the present sample held or decaying, or the
        learned forecast from the samples up to the present."""
        g = self._batch.cfg.sim.g
        if self.forecaster is not None:          # learned: rows start .. start + k only
            now = min(k, length - 1)
            fc, a = self.forecaster, self.adaptive
            adaptive = self.settings.prediction == "adaptive"
            reach = adaptive_reach(fc, a) if adaptive else fc.history_steps
            lo = max(0, now - reach)                    # only the rows the forecast reads
            cue = np.array(data[start + lo:start + now + 1], dtype=np.float64)
            cue[:, 2] += g
            past = fc.history(cue, now - lo)
            knots = adaptive_knots(fc, cue, now - lo, a) if adaptive else None
            return fc.path(past, n, knots)
        if self.settings.prediction == "preview":
            rows = start + np.minimum(k + np.arange(n), length - 1)
            w = data[rows].copy()
        else:
            now = data[start + min(k, length - 1)].copy()
            w = np.repeat(now[None], n, axis=0)
            if self.settings.prediction == "decay":
                now[2] += g
                tau = self.settings.decay_time_s
                decay = np.exp(-(np.arange(n) + 1) * self._batch.cfg.sim.dt / tau)
                w = now[None] * decay[:, None]
                w[:, 2] -= g
        w[:, 2] += g
        return w

    def solve_stats(self) -> dict[str, float]:
        """Over every member's decisions so far: their count, the QP solve time (OSQP's update
        and solve) and the whole decision's time (the model's linearisation, the condensed QP
        and the solve) [s], wall clock, and the decision's CPU time (``decision_cpu``: what it
        takes on a core of its own when the machine is shared), as mean, median, 95th
        percentile and max; the real-time factor of one member on one core (decision interval
        / mean decision time; wall clock, and ``_cpu`` on CPU time), the fallbacks (a
        solve that failed: the command braked) and the inaccurate solves (OSQP's
        ``solved inaccurate`` or its iteration cap)."""
        plans = self._plans
        t = np.concatenate([np.asarray(p.solve_times) for p in plans]) if plans else \
            np.zeros(0)
        d = np.concatenate([np.asarray(p.decision_times) for p in plans]) if plans else \
            np.zeros(0)
        if t.size == 0:
            return {"decisions": 0.0}
        cpu = np.concatenate([np.asarray(p.decision_cpu) for p in plans])
        interval = self._batch.cfg.decision_interval
        out = {"decisions": float(t.size)}
        for key, x in (("solve", t), ("decision", d), ("decision_cpu", cpu)):
            out.update({f"{key}_mean_s": float(x.mean()), f"{key}_median_s": float(np.median(x)),
                        f"{key}_p95_s": float(np.quantile(x, 0.95)),
                        f"{key}_max_s": float(x.max())})
        out["real_time_factor"] = float(interval / d.mean())
        out["real_time_factor_cpu"] = float(interval / cpu.mean())
        out["fallbacks"] = float(sum(p.fallbacks for p in plans))
        out["inaccurate"] = float(sum(p.inaccurate for p in plans))
        return out

    def timing_note(self) -> str:
        """One sentence of :meth:`solve_stats` for a report."""
        st = self.solve_stats()
        if not st.get("decisions"):
            return f"{self.name}: no decisions"
        return (f"{self.name}: {int(st['decisions'])} decisions; QP solve (OSQP) per decision "
                f"mean {1e3 * st['solve_mean_s']:.2f} ms, median "
                f"{1e3 * st['solve_median_s']:.2f} ms, 95th percentile "
                f"{1e3 * st['solve_p95_s']:.2f} ms, max {1e3 * st['solve_max_s']:.1f} ms; "
                f"whole decision (linearisation, condensed QP, solve) mean "
                f"{1e3 * st['decision_mean_s']:.2f} ms, 95th percentile "
                f"{1e3 * st['decision_p95_s']:.2f} ms, max {1e3 * st['decision_max_s']:.1f} ms "
                f"(wall clock), CPU time mean {1e3 * st['decision_cpu_mean_s']:.2f} ms, 95th "
                f"percentile {1e3 * st['decision_cpu_p95_s']:.2f} ms: real-time factor "
                f"{st['real_time_factor']:.1f} (wall clock), {st['real_time_factor_cpu']:.1f} "
                f"(CPU time) for one member on one core (decision interval / mean decision "
                f"time; one BLAS thread); {int(st['fallbacks'])} failed solves, "
                f"{int(st['inaccurate'])} inaccurate")

    def save(self, path: str | Path) -> Path:
        """Write the settings as a YAML file that ``mpc:PATH`` reads; returns the path."""
        import yaml

        from washout_gym.envs.util.io import atomic_write_text

        data = {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in asdict(self.settings).items()
                if not (self.preview and k == "prediction") and not (k == "forecaster"
                                                                     and not v)}
        fc = self.settings.forecaster
        if fc and not fc.startswith("pkg:"):        # relative to the file, as read() reads it
            data["forecaster"] = os.path.relpath(fc, str(Path(path).resolve().parent))
        return atomic_write_text(path, yaml.safe_dump(data, sort_keys=False))

    @classmethod
    def load(cls, path: str | Path, name: str | None = None,
             preview: bool = False) -> MPCAgent:
        """An agent with the settings of the YAML file ``path`` (:meth:`MPCSettings.read`)."""
        return cls(name, MPCSettings.read(path), preview)


__all__ = ["LEARNED_PREDICTIONS", "PREDICTIONS", "CueingMPC", "CueingModel", "MPCAgent",
           "MPCSettings", "blocks_of"]
