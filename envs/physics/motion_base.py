"""Motion bases: command limiting, servo response and integration to the cab pose, and the
cab's cues at the pilot's head (SPEC sections 3 and 5; seed sections 2, 5, Figure 10).

Two bases share one step (:meth:`MotionBase.step`):

- :class:`SPMSEmulationBase` — the seed's scheme: the FSAA driven so that it moves like the
  synergistic six-post system (SPMS). Translational position limits are predicted every step
  from the leg lengths (seed Appendix A, or the exact all-legs method); rotational limits are
  fixed (seed Table 2); velocities are limited on the parabolic envelope (Appendix B) and then
  in acceleration with the lower of the two bases' limits (seed section 5); the stroke guard
  (beyond the seed) scales a step back so that no leg leaves its stroke.
- :class:`FSAABase` — the FSAA on its own, provisional, per-axis limits (seed Table 1); its
  "guard" is the hardware end stop: a step is scaled back so no axis passes its position limit.

Pose and velocity layout, ``(B, 6)``: x, y, z [m, m/s; simulator frame S: x fwd, y right,
z UP] and phi, theta, psi [rad, rad/s Euler rates]. The commanded velocities come from the
washout (:mod:`washout_gym.envs.physics.washout`).

Servo: each axis follows its (limited) velocity command through a first-order velocity loop of
bandwidth ``servo_bandwidth`` [rad/s], discretised exactly (ZOH): the FSAA is a velocity-command
system (seed section 2). Position integrates the servo velocity (forward Euler, then the guard).

Order of operations, and why: drift compensation is applied by the washout *before* limiting
(SPEC section 4), so the limiter, not the washout, has the last word on velocity; a stroke-guard
scale-back sets the servo velocity to the velocity actually flown, and the next acceleration
limit starts from it.

Compiled path: the SPMS step up to the stroke check (limits, parabolic and acceleration limits,
servo, candidate pose and its kinematics) is one numba kernel, :func:`spms_base_step`, built
from the per-member helpers of :mod:`~washout_gym.envs.physics.hexapod` and
:mod:`~washout_gym.envs.physics.limiter`; the stroke check (:func:`spms_check_1`) and the cab cues
(:func:`cab_cues_step`) likewise. Only the rare stroke-guard scale-back (bisection) runs in
numpy. :mod:`washout_gym.envs.physics.kernels` fuses these kernels into one call per sim step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.config import SimConfig
from washout_gym.envs.physics.frames import (
    body_rates_1,
    rotation_1,
    rotation_matrix,
    specific_force_1,
)
from washout_gym.envs.physics.hexapod import Hexapod, leg_lengths_1, leg_limits_1, leg_vectors_1
from washout_gym.envs.physics.jit import A1, A2, A3, B1, F8, c64
from washout_gym.envs.physics.limiter import (
    StrokeGuard,
    acceleration_limit,
    acceleration_limit_1,
    inside_1,
    lower_acceleration_limits,
    parabolic_limit_1,
    parabolic_velocity_limit,
)

Array = NDArray[np.float64]
_TOL = 1e-9


@numba.njit((A2, A2, A2, A2, A3, A2, A2, F8, F8, F8, F8, F8, B1, A1, A1, A1, F8, F8),
            cache=True)
def spms_base_step(pose: Array, velocity: Array, command: Array, v_des: Array, l_now: Array,
                   upper: Array, lower: Array, neutral_height: float, leg_min: float,
                   leg_max: float, lmin2: float, lmax2: float, seed: bool, p_l: Array,
                   v_l: Array, a_l: Array, servo_alpha: float, dt: float
                   ) -> tuple[Array, Array, Array, Array, Array, Array, Array, Array, Array,
                              NDArray[np.bool_], NDArray[np.bool_]]:  # pragma: no cover
    """The SPMS step of :meth:`MotionBase.step` up to the stroke guard, whole batch.

    ``pose``, ``velocity``, ``command`` ``(B, 6)``: the current pose [m, rad; S frame], servo
    velocity and last limited command [m/s, rad/s]; ``v_des`` ``(B, 6)`` the washout's desired
    velocity; ``l_now`` ``(B, 6, 3)`` the current pose's leg vectors [m, fixed frame]; the
    hexapod's attach points and stroke (squared ends ``lmin2``, ``lmax2`` [m²]) and limit
    method (``seed``); ``p_l``, ``v_l``, ``a_l`` ``(6,)`` the position (Table 2), velocity and
    acceleration limits; servo ZOH coefficient [-]; ``dt`` [s].

    Returns new arrays: ``neg``, ``pos`` (limits used), ``v`` (limited command), ``vel`` (servo
    velocity), ``step`` (pose change), ``cand`` (``pose + step``), its rotation ``T``
    ``(B, 3, 3)``, leg vectors ``(B, 6, 3)`` and lengths ``(B, 6)``, ``ok`` ``(B,)`` (every leg
    in its stroke and every angle within its limit at ``cand``) and ``envelope`` ``(B,)``.
    """
    nb = pose.shape[0]
    neg = np.empty((nb, 6))
    pos = np.empty((nb, 6))
    v = np.empty((nb, 6))
    vel = np.empty((nb, 6))
    step = np.empty((nb, 6))
    cand = np.empty((nb, 6))
    T = np.empty((nb, 3, 3))
    l = np.empty((nb, 6, 3))
    legs = np.empty((nb, 6))
    ok = np.empty(nb, dtype=np.bool_)
    envelope = np.empty(nb, dtype=np.bool_)
    len2 = np.empty(6)
    for b in range(nb):
        leg_limits_1(pose[b], l_now[b], seed, lmin2, lmax2, p_l[:3], neg[b, :3], pos[b, :3],
                     len2)
        hit = False
        for a in range(6):
            if a >= 3:
                neg[b, a] = -p_l[a]
                pos[b, a] = p_l[a]
            vp = parabolic_limit_1(pose[b, a], v_des[b, a], neg[b, a], pos[b, a], v_l[a],
                                   a_l[a])
            va = acceleration_limit_1(vp, command[b, a], a_l[a], dt)
            hit = hit or vp != v_des[b, a] or va != vp
            v[b, a] = va
            vs = velocity[b, a] + servo_alpha * (va - velocity[b, a])
            vel[b, a] = vs
            step[b, a] = vs * dt
            cand[b, a] = pose[b, a] + step[b, a]
        envelope[b] = hit
        rotation_1(cand[b, 3], cand[b, 4], cand[b, 5], T[b])
        leg_vectors_1(cand[b], T[b], upper, lower, neutral_height, l[b])
        leg_lengths_1(l[b], legs[b])
        ok[b] = inside_1(cand[b], legs[b], leg_min, leg_max, p_l[3:])
    return neg, pos, v, vel, step, cand, T, l, legs, ok, envelope


@numba.njit(cache=True)
def spms_check_1(pose: Array, legs: Array, leg_min: float, leg_max: float, p_l: Array,
                 tol: float, margins: Array) -> bool:  # pragma: no cover - compiled
    """One member's stroke check: leg margins min(L - L_min, L_max - L) [m] into ``margins``
    ``(6,)``; returns True where a leg is out by more than ``tol`` [m] or an angle of ``pose``
    ``(6,)`` is past its limit ``p_l[3:]`` [rad] by more than ``tol``."""
    bad = False
    for i in range(6):
        m = min(legs[i] - leg_min, leg_max - legs[i])
        margins[i] = m
        bad = bad or m < -tol
    for k in range(3):
        bad = bad or np.abs(pose[3 + k]) > p_l[3 + k] + tol
    return bad


@numba.njit((A2, A2, F8, F8, A1, F8), cache=True)
def spms_check(pose: Array, legs: Array, leg_min: float, leg_max: float, p_l: Array,
               tol: float) -> tuple[Array, NDArray[np.bool_]]:  # pragma: no cover - compiled
    """:func:`spms_check_1` over the batch: ``(margins (B, 6) [m], violation (B,))``."""
    nb = pose.shape[0]
    margins = np.empty((nb, 6))
    violation = np.empty(nb, dtype=np.bool_)
    for b in range(nb):
        violation[b] = spms_check_1(pose[b], legs[b], leg_min, leg_max, p_l, tol, margins[b])
    return margins, violation


@numba.njit((A2, A2, A3, A2, A2, A1, F8, F8), cache=True)
def cab_cues_step(pose: Array, velocity: Array, T: Array, prev_velocity: Array,
                  prev_rate: Array, head: Array, g: float,
                  dt: float) -> tuple[Array, Array]:  # pragma: no cover - compiled
    """:meth:`CabCues.step` for the whole batch; ``prev_velocity`` ``(B, 6)`` and
    ``prev_rate`` ``(B, 3)`` are advanced in place. Returns new ``(f (B, 3) [m/s², cab body
    axes], omega (B, 3) [rad/s, cab body axes])``."""
    nb = pose.shape[0]
    f = np.empty((nb, 3))
    omega = np.empty((nb, 3))
    inv_dt = 1.0 / dt
    a = np.empty(3)
    w = np.empty(3)
    al = np.empty(3)
    for b in range(nb):
        # servo acceleration [m/s², fixed frame, z down]: S is z up
        a[0] = (velocity[b, 0] - prev_velocity[b, 0]) * inv_dt
        a[1] = (velocity[b, 1] - prev_velocity[b, 1]) * inv_dt
        a[2] = (velocity[b, 2] - prev_velocity[b, 2]) * -inv_dt
        w[0], w[1], w[2] = body_rates_1(pose[b, 3], pose[b, 4], velocity[b, 3],
                                        velocity[b, 4], velocity[b, 5])
        for i in range(3):
            al[i] = (w[i] - prev_rate[b, i]) / dt
            omega[b, i] = w[i]
            prev_rate[b, i] = w[i]
        specific_force_1(T[b], a, w, al, head, g, f[b])
        for i in range(6):
            prev_velocity[b, i] = velocity[b, i]
    return f, omega


@dataclass(frozen=True)
class BaseStep:
    """What one base step did, per batch member.

    pose, velocity: ``(B, 6)`` after the step (layout of the module docstring).
    limits_neg, limits_pos: ``(B, 6)`` position limits used this step [m, rad] (S frame).
    margins: ``(B, 6)`` leg margins to the stroke [m] (SPMS) or axis margins to the position
        limits [m, rad] (FSAA); negative = violated.
    envelope_hit: ``(B,)`` the parabolic/velocity envelope or the acceleration limit clipped a
        command on some axis. guard: ``(B,)`` the stroke guard (or end stop) scaled the step.
    violation: ``(B,)`` a leg left its stroke or an axis passed a hardware limit.
    legs: ``(B, 6)`` leg lengths [m] (SPMS; NaN for the FSAA).
    """

    pose: Array
    velocity: Array
    limits_neg: Array
    limits_pos: Array
    margins: Array
    envelope_hit: NDArray[np.bool_]
    guard: NDArray[np.bool_]
    violation: NDArray[np.bool_]
    legs: Array


class MotionBase:
    """Shared state and step of a motion base; subclasses supply the limits and the guard."""

    def __init__(self, batch: int, sim: SimConfig, vel_limits: Array, acc_limits: Array,
                 pos_limits: Array) -> None:
        self.batch = batch
        self.dt = sim.dt
        self.v_l = np.asarray(vel_limits, dtype=np.float64)     # (6,)
        self.a_l = np.asarray(acc_limits, dtype=np.float64)     # (6,)
        self.p_l = np.asarray(pos_limits, dtype=np.float64)     # (6,) absolute
        self.servo_alpha = 1.0 - np.exp(-sim.servo_bandwidth * sim.dt)
        self.guard_enabled = sim.stroke_guard
        self.pose = np.zeros((batch, 6))
        self.velocity = np.zeros((batch, 6))   # servo (actual) velocity
        self.command = np.zeros((batch, 6))    # last limited velocity command

    def reset(self, idx: NDArray[np.bool_] | NDArray[np.intp] | None = None) -> None:
        sel = slice(None) if idx is None else idx
        self.pose[sel] = 0.0
        self.velocity[sel] = 0.0
        self.command[sel] = 0.0

    # --- hooks -----------------------------------------------------------------------------
    def position_limits(self, pose: Array) -> tuple[Array, Array]:
        raise NotImplementedError

    def guard(self, pose: Array, step: Array) -> tuple[Array, NDArray[np.bool_]]:
        raise NotImplementedError

    def check(self, pose: Array) -> tuple[Array, NDArray[np.bool_], Array]:
        """(margins, violation, legs) of a pose."""
        raise NotImplementedError

    # --- the step --------------------------------------------------------------------------
    def step(self, v_desired: Array) -> BaseStep:
        """Advance one sim step under the desired velocity ``(B, 6)`` from the washout."""
        pose = self.pose
        neg, pos = self.position_limits(pose)
        v, hit_p = parabolic_velocity_limit(pose, v_desired, neg, pos, self.v_l, self.a_l)
        v, hit_a = acceleration_limit(v, self.command, self.a_l, self.dt)
        vel = self.velocity + self.servo_alpha * (v - self.velocity)
        step = vel * self.dt
        if self.guard_enabled:
            step, guarded = self.guard(pose, step)
            if guarded.any():
                vel = np.where(guarded[:, None], step / self.dt, vel)
                v = np.where(guarded[:, None], vel, v)
        else:
            guarded = np.zeros(self.batch, dtype=bool)
        new_pose = pose + step
        self.pose = new_pose
        self.velocity = vel
        self.command = v
        margins, violation, legs = self.check(new_pose)
        envelope = (hit_p | hit_a).any(axis=1)
        return BaseStep(new_pose, vel, neg, pos, margins, envelope, guarded, violation, legs)

    @property
    def rotation(self) -> Array:
        """``(B, 3, 3)`` T of the current pose (cab body axes -> fixed frame)."""
        return rotation_matrix(self.pose[:, 3:])


class SPMSEmulationBase(MotionBase):
    """The SPMS emulated on the FSAA (the seed's scheme).

    The kinematics of the current pose (rotation T, leg vectors, leg lengths) are computed once
    per step, when the pose is reached, and reused by the next step's limit prediction, the
    stroke check and the cab cues. The step is the compiled :func:`spms_base_step` and
    :func:`spms_check`; the stroke guard's scale-back (:meth:`StrokeGuard.apply`) runs only
    for a step that would take a leg out.
    """

    def __init__(self, batch: int, sim: SimConfig) -> None:
        spms = sim.spms
        p, v, a = spms.limits.arrays()
        a = lower_acceleration_limits(spms.limits, sim.fsaa.limits)
        super().__init__(batch, sim, v, a, p)
        self.hexapod = Hexapod(spms.geometry, p[:3])
        self.method = sim.limit_method
        self._seed = self.method == "seed"
        self._stroke_guard = StrokeGuard(self.hexapod, angle_limits=p[3:])
        self.p_l = c64(self.p_l)
        self.v_l = c64(self.v_l)
        self.a_l = c64(self.a_l)
        self._set_kinematics(self.pose)

    def _set_kinematics(self, pose: Array, T: Array | None = None) -> None:
        self._T = rotation_matrix(pose[:, 3:]) if T is None else T
        self._l = self.hexapod.leg_vectors(pose, self._T)
        self._legs = np.sqrt((self._l * self._l).sum(axis=2))

    def reset(self, idx: NDArray[np.bool_] | NDArray[np.intp] | None = None) -> None:
        super().reset(idx)
        self._set_kinematics(self.pose)

    @property
    def rotation(self) -> Array:
        return self._T

    def kernel_args(self) -> tuple:
        """The constants of :func:`spms_base_step` after ``l_now`` (for the fused sim step)."""
        hx = self.hexapod
        return (hx.upper, hx.lower, hx.neutral_height, hx.leg_min, hx.leg_max, hx._lmin2,
                hx._lmax2, self._seed, self.p_l, self.v_l, self.a_l, self.servo_alpha,
                self.dt)

    def step(self, v_desired: Array) -> BaseStep:
        """Advance one sim step under the desired velocity ``(B, 6)`` from the washout."""
        out = spms_base_step(c64(self.pose), c64(self.velocity), c64(self.command),
                             c64(v_desired), c64(self._l), *self.kernel_args())
        return self.finish(*out)

    def finish(self, neg: Array, pos: Array, v: Array, vel: Array, step: Array, cand: Array,
               T: Array, l: Array, legs: Array, ok: NDArray[np.bool_],
               envelope: NDArray[np.bool_],
               checked: tuple[Array, NDArray[np.bool_]] | None = None) -> BaseStep:
        """Complete a step from :func:`spms_base_step`'s outputs: the stroke guard where a leg
        would leave its stroke, the stroke check (unless ``checked``, its ``(margins,
        violation)``, is given), and the new state."""
        pose = self.pose
        if checked is None and self.guard_enabled and not ok.all():
            step, guarded = self._stroke_guard.apply(pose, step)
            vel = np.where(guarded[:, None], step / self.dt, vel)
            v = np.where(guarded[:, None], vel, v)
            cand = pose + step
            T = rotation_matrix(cand[:, 3:])
            l = self.hexapod.leg_vectors(cand, T)
            legs = np.sqrt((l * l).sum(axis=2))
            checked = None
        else:
            guarded = np.zeros(self.batch, dtype=bool)
        if checked is None:
            checked = spms_check(c64(cand), c64(legs), self.hexapod.leg_min, self.hexapod.leg_max,
                                 self.p_l, _TOL)
        margins, violation = checked
        self.pose, self.velocity, self.command = cand, vel, v
        self._T, self._l, self._legs = T, l, legs
        return BaseStep(cand, vel, neg, pos, margins, envelope, guarded, violation, legs)

    def position_limits(self, pose: Array) -> tuple[Array, Array]:
        legs = self._l if pose is self.pose else None
        tneg, tpos = self.hexapod.predict_limits(pose, self.method, legs)
        neg = np.empty_like(pose)
        posl = np.empty_like(pose)
        neg[:, :3] = tneg
        posl[:, :3] = tpos
        neg[:, 3:] = -self.p_l[3:]
        posl[:, 3:] = self.p_l[3:]
        return neg, posl

    def guard(self, pose: Array, step: Array) -> tuple[Array, NDArray[np.bool_]]:
        ok = self._stroke_guard.inside(pose + step)
        if ok.all():
            return step, ~ok
        return self._stroke_guard.apply(pose, step)

    def check(self, pose: Array) -> tuple[Array, NDArray[np.bool_], Array]:
        if pose is self.pose:
            legs = self._legs
        else:
            legs = self.hexapod.leg_lengths(pose)
        margins, violation = spms_check(c64(pose), c64(legs), self.hexapod.leg_min,
                                        self.hexapod.leg_max, self.p_l, _TOL)
        return margins, violation, legs


class FSAABase(MotionBase):
    """The FSAA on its own per-axis limits (provisional seed Table 1)."""

    def __init__(self, batch: int, sim: SimConfig) -> None:
        p, v, a = sim.fsaa.limits.arrays()
        super().__init__(batch, sim, v, a, p)
        self._nan_legs = np.full((batch, 6), np.nan)

    def position_limits(self, pose: Array) -> tuple[Array, Array]:
        lim = np.broadcast_to(self.p_l, pose.shape)
        return -lim, lim

    def guard(self, pose: Array, step: Array) -> tuple[Array, NDArray[np.bool_]]:
        target = pose + step
        clipped = np.clip(target, -self.p_l, self.p_l)
        guarded: NDArray[np.bool_] = (clipped != target).any(axis=1)
        return clipped - pose, guarded

    def check(self, pose: Array) -> tuple[Array, NDArray[np.bool_], Array]:
        margins = self.p_l - np.abs(pose)
        violation = np.asarray((margins < -_TOL).any(axis=1), dtype=bool)
        return margins, violation, self._nan_legs[: pose.shape[0]].copy()


def make_base(batch: int, sim: SimConfig) -> MotionBase:
    """The base named by ``sim.base`` ('spms' or 'fsaa')."""
    if sim.base == "spms":
        return SPMSEmulationBase(batch, sim)
    return FSAABase(batch, sim)


class CabCues:
    """The cab's cues at the pilot's head: specific force (gravity through the attitude) and
    angular rate, in cab body axes (SPEC section 3).

    The cab's translational acceleration is the finite difference of the servo velocity over
    the step, its angular acceleration that of the body rate. Compiled: :func:`cab_cues_step`.
    """

    def __init__(self, batch: int, sim: SimConfig) -> None:
        self.dt = sim.dt
        self.g = sim.g
        self.head = c64(sim.pilot_head)
        self.prev_velocity = np.zeros((batch, 6))
        self.prev_rate = np.zeros((batch, 3))

    def reset(self, idx: NDArray[np.bool_] | NDArray[np.intp] | None = None) -> None:
        sel = slice(None) if idx is None else idx
        self.prev_velocity[sel] = 0.0
        self.prev_rate[sel] = 0.0

    def step(self, pose: Array, velocity: Array, T: Array | None = None
             ) -> tuple[Array, Array]:
        """Returns (f_sim [m/s², cab body axes], omega_sim [rad/s, cab body axes]), ``(B, 3)``.

        ``T``: the rotation matrix of ``pose`` if known (saves recomputing it)."""
        pose = c64(pose)
        T = rotation_matrix(pose[:, 3:]) if T is None else c64(T)
        f, omega = cab_cues_step(pose, c64(velocity), T,
                                 self.prev_velocity, self.prev_rate, self.head, self.g,
                                 self.dt)
        return f, omega
