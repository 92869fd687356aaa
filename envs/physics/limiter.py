"""Command limiting of the SPMS emulation (seed section 5, Figure 10, Appendix B;
docs/physics.md §5).

Per sim step, per axis, in this order (the caller, :mod:`.motion_base`, chains
them):

1. position limits: translational ones predicted from the leg lengths
   (:func:`~washout_gym.envs.physics.hexapod.leg_limits_1`, seed Appendix A), angular ones
   fixed (seed Table 2) -- assembled by the motion base's step
   (:meth:`~washout_gym.envs.physics.motion_base.MotionBase.position_limits`);
2. position-velocity parabolic limiting (seed Appendix B) -- :func:`parabolic_velocity_limit`;
3. acceleration limiting with the lower of the two bases' acceleration limits (seed section 5)
   -- :func:`acceleration_limit`, :func:`lower_acceleration_limits`;
4. beyond the seed, the stroke guard: the step actually taken is scaled back so that no leg
   leaves its stroke -- :class:`StrokeGuard`.

Layout: axis arrays are ``(B, 6)`` in the order x, y, z [m, m/s, m/s²; simulator frame S: x fwd,
y right, z UP], roll, pitch, yaw [rad, rad/s, rad/s²; Euler angles phi, theta, psi and their
rates], or anything broadcastable to that (e.g. ``(6,)`` limits).

Each rule is one per-axis compiled (numba) function (:func:`parabolic_limit_1`,
:func:`acceleration_limit_1`, :func:`axis_margin`); the public functions apply it elementwise
over broadcast arrays, and the motion base's compiled step calls it directly (one
implementation). The limits are one typed record, :data:`AXIS_LIMITS`; the stroke guard's
settings another, :data:`GUARD_SETTINGS`. :func:`workspace_margin` is the one test of "inside":
every leg in its stroke (:func:`~washout_gym.envs.physics.hexapod.leg_margin`) and every angle
within its limit (:func:`axis_margin`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from washout_gym.envs.config import AxisLimits
from washout_gym.envs.physics.frames import rotation_cs
from washout_gym.envs.physics.hexapod import (
    KINEMATICS,
    Hexapod,
    leg_lengths_1,
    leg_margin,
    leg_vectors_1,
)
from washout_gym.envs.physics.jit import A1, A2, F8, Record, c64, kernel, records, struct

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

GUARD_ITERATIONS = 20
"""Bisection steps of :class:`StrokeGuard`: 2^-20 < 1e-6, the precision of the scale factor."""

GUARD_STANDOFF = 1e-5
"""How far inside the stroke ends the guard's closed form aims [m] (10 µm): it absorbs the
curvature of one sim step's rotation, so the first estimate is almost always inside."""

VIOLATION_TOL = 1e-9
"""A leg or axis counts as out of its limit when it is past it by more than this [m or rad]:
a difference below it is rounding, not a violation."""


AXIS_LIMITS = struct([("position", np.float64, (6,)), ("velocity", np.float64, (6,)),
                      ("acceleration", np.float64, (6,))])
"""Per-axis limits of a motion base (record type): x, y, z [m, m/s, m/s²; S frame], phi,
theta, psi [rad, rad/s, rad/s²]; position limits are absolute (+-)."""

GUARD_SETTINGS = struct([("angle_limits", np.float64, (3,)), ("standoff", np.float64),
                         ("iterations", np.int64)])
"""The stroke guard's settings (record type): +- phi, theta, psi limits [rad], the standoff
[m] (:data:`GUARD_STANDOFF`), bisection iterations."""

_KINEMATICS = records(KINEMATICS)
_GUARD = records(GUARD_SETTINGS)


@kernel()
def parabolic_limit_1(x: float, v_cmd: float, p_neg: float, p_pos: float, v_l: float,
                      a_l: float) -> float:  # pragma: no cover - compiled
    """One axis of :func:`parabolic_velocity_limit`: the limited command [m/s or rad/s].

    ``min(max(v_cmd, -v_neg), v_pos)`` with both envelopes >= 0 needs only the envelope of the
    side the command heads for, so only that one is computed (one square root, not two)."""
    two_a = 2.0 * a_l
    if v_cmd >= 0.0:
        return min(v_cmd, min(v_l, np.sqrt(two_a * max(p_pos - x, 0.0))))
    if v_cmd < 0.0:
        return max(v_cmd, -min(v_l, np.sqrt(two_a * max(x - p_neg, 0.0))))
    return v_cmd  # NaN


@kernel()
def acceleration_limit_1(v_cmd: float, v_prev: float, a_l: float,
                         dt: float) -> float:  # pragma: no cover - compiled
    """One axis of :func:`acceleration_limit`: the limited command [m/s or rad/s]."""
    dv = a_l * dt
    return min(max(v_cmd, v_prev - dv), v_prev + dv)


@kernel()
def axis_margin(x: float, limit: float) -> float:  # pragma: no cover - compiled
    """Distance [m or rad] of a coordinate ``x`` to the nearer of its limits +-``limit``;
    negative = past it."""
    return limit - np.abs(x)


@kernel()
def workspace_margin(pose: Array, legs: Array, kin: Record, angle_limits: Array,
                     margins: Array, col: int) -> float:  # pragma: no cover - compiled
    """The smallest margin of one SPMS pose ``pose`` ``(6,)`` with leg lengths ``legs``
    ``(6,)`` [m]: to the stroke ends (:func:`~.hexapod.leg_margin`) [m] and to the angular
    limits ``angle_limits`` ``(3,)`` (:func:`axis_margin`) [rad]; >= 0 is inside. The six leg
    margins go to ``margins[col + i]``."""
    m = np.inf
    for i in range(6):
        mi = leg_margin(legs[i], kin.leg_min, kin.leg_max)
        margins[col + i] = mi
        m = min(m, mi)
    for k in range(3):
        m = min(m, axis_margin(pose[3 + k], angle_limits[k]))
    return m


@kernel((A1, A1, A1, A1, A1, A1))
def _parabolic_flat(x: Array, v: Array, pn: Array, pp: Array, vl: Array,
                    al: Array) -> Array:  # pragma: no cover - compiled
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = parabolic_limit_1(x[i], v[i], pn[i], pp[i], vl[i], al[i])
    return out


@kernel((A1, A1, A1, F8))
def _acceleration_flat(v: Array, vp: Array, al: Array,
                       dt: float) -> Array:  # pragma: no cover - compiled
    out = np.empty(v.size)
    for i in range(v.size):
        out[i] = acceleration_limit_1(v[i], vp[i], al[i], dt)
    return out


def _flat(*arrays: ArrayLike) -> tuple[tuple[int, ...], list[Array]]:
    """Broadcast to a common shape; return it and each array raveled (contiguous float64)."""
    arrs = [np.asarray(a, dtype=np.float64) for a in arrays]
    shape = np.broadcast_shapes(*(a.shape for a in arrs))
    return shape, [np.array(np.broadcast_to(a, shape), order="C").ravel() for a in arrs]


def lower_acceleration_limits(spms: AxisLimits, fsaa: AxisLimits) -> Array:
    """The acceleration limits of the SPMS emulation [m/s² x3, rad/s² x3], ``(6,)``: per axis
    the lower of the two bases' (seed section 5: "within the lower acceleration capability of
    the two motion bases"; SPMS from seed Table 2, FSAA from the provisional Table 1)."""
    return np.minimum(np.asarray(spms.acceleration, dtype=np.float64),
                      np.asarray(fsaa.acceleration, dtype=np.float64))


def parabolic_knee(p: ArrayLike, v_l: ArrayLike, a_l: ArrayLike) -> Array:
    """The knee p' = p - v_l² / (2 a_l) of the position-velocity envelope (seed Appendix B):
    the position [m or rad] from which braking at a_l from v_l just stops at p.

    Args:
        p: position limit magnitude [m or rad].
        v_l: velocity limit [m/s or rad/s] > 0.
        a_l: acceleration limit [m/s² or rad/s²] > 0. All three broadcastable arrays.
    """
    p = np.asarray(p, dtype=np.float64)
    v_l = np.asarray(v_l, dtype=np.float64)
    return p - v_l * v_l / (2.0 * np.asarray(a_l, dtype=np.float64))


def parabolic_velocity_limit(x: ArrayLike, v_cmd: ArrayLike, p_neg: ArrayLike,
                             p_pos: ArrayLike, v_l: ArrayLike, a_l: ArrayLike
                             ) -> tuple[Array, BoolArray]:
    """Position-velocity parabolic limiting of a velocity command (seed Appendix B, eqs.
    B15-B21; docs/physics.md §5).

    The envelope on the side the motion heads for (positive v_cmd: toward ``p_pos``; negative:
    toward ``p_neg``) is

        |v| <= min(v_l, sqrt(2 a_l · max(room, 0))),   room = p_pos - x  or  x - p_neg,

    i.e. v_l up to the knee p' = p - v_l²/(2 a_l), the braking parabola sqrt(2 a_l (p - x))
    (the OCR's "sqrt(lag_l(...))" of B17) from the knee to the limit, and 0 at or beyond the
    limit (B21: outward motion stops). The envelope is continuous at the knee.

    Inward/outward: the seed (B17-B20) tests the sign of x_current · v_desired, i.e. motion
    relative to the centre 0, and grants v_l to inward motion. Here the limit of the side the
    motion heads for decides, which is needed because the predicted translational limits
    differ on the two sides and need not straddle 0 by much. When they do straddle it with
    the knees on their own sides (p'_neg <= 0 <= p'_pos, the usual case) the two rules agree:
    inward motion never lies beyond the knee of the side it heads for, so it gets v_l. A pose
    beyond a limit can always move back in (up to v_l).

    Args:
        x: position used for the envelope [m, S frame, or rad]: the seed uses the desired
            position; the motion base passes the current pose.
        v_cmd: velocity command [m/s or rad/s].
        p_neg: position limit on the negative side [m, S frame, or rad] (a signed coordinate,
            usually < 0).
        p_pos: position limit on the positive side [m, S frame, or rad] (a signed coordinate,
            usually > 0).
        v_l: velocity limit [m/s or rad/s] > 0.
        a_l: acceleration limit [m/s² or rad/s²] > 0.
            All six broadcastable to a common shape, typically ``(B, 6)``.

    Returns:
        ``(v, hit)``: the limited velocity command [m/s or rad/s] and a bool mask, True where
        the command was clipped.
    """
    shape, (x_, v_, pn, pp, vl, al) = _flat(x, v_cmd, p_neg, p_pos, v_l, a_l)
    v = _parabolic_flat(x_, v_, pn, pp, vl, al).reshape(shape)
    return v, v != v_.reshape(shape)


def acceleration_limit(v_cmd: ArrayLike, v_prev: ArrayLike, a_l: ArrayLike, dt: float
                       ) -> tuple[Array, BoolArray]:
    """Acceleration limiting (seed section 5, Figure 10): the change of the velocity command
    over one step is clipped to +-a_l·dt.

    Args:
        v_cmd: velocity command [m/s or rad/s], e.g. ``(B, 6)``.
        v_prev: the previous step's (limited) velocity command, same unit and shape.
        a_l: acceleration limit [m/s² or rad/s²] > 0 (broadcastable; for the SPMS emulation
            :func:`lower_acceleration_limits`).
        dt: sim step [s] > 0.

    Returns:
        ``(v, hit)``: the limited command and a bool mask, True where it was clipped. An
        unclipped entry is returned bit for bit.
    """
    shape, (v_, vp, al) = _flat(v_cmd, v_prev, a_l)
    v = _acceleration_flat(v_, vp, al, float(dt)).reshape(shape)
    return v, v != v_.reshape(shape)


class StrokeGuard:
    """Last-line stroke protection (beyond the seed; docs/physics.md §5, "Stroke guard").

    Each axis's predicted limit assumes the other five stand still, so combined motion can
    still carry a leg out of [L_min, L_max]. :meth:`apply` checks the next pose by inverse
    kinematics and scales the whole 6-axis step back when it would.

    It also keeps the attitude inside the fixed angular limits (``angle_limits``, seed
    Table 2): the servo's lag can carry an angle a little past the point where the parabolic
    envelope stopped its command, and a real motion base's safety monitor guards both.

    Args:
        hexapod: the kinematics whose stroke is guarded.
        angle_limits: ``(3,)`` +- limits of phi, theta, psi [rad]; None = legs only.

    Attributes:
        settings: ``(1,)`` the :data:`GUARD_SETTINGS` record the compiled step takes.
    """

    def __init__(self, hexapod: Hexapod, iterations: int = GUARD_ITERATIONS,
                 angle_limits: ArrayLike | None = None) -> None:
        self.hexapod = hexapod
        self.iterations = int(iterations)
        self.angle_limits = (np.full(3, np.inf) if angle_limits is None
                             else c64(angle_limits))
        self.settings = np.zeros(1, dtype=GUARD_SETTINGS)
        self.settings["angle_limits"] = self.angle_limits
        self.settings["standoff"] = GUARD_STANDOFF
        self.settings["iterations"] = self.iterations

    def apply(self, pose: Array, step: Array) -> tuple[Array, BoolArray]:
        """Scale ``step`` so that ``pose + step`` keeps every leg in its stroke (and every
        angle inside its limit); compiled, one member at a time (:func:`guard_1`).

        For a member whose ``pose + step`` is outside, the scale factor alpha in [0, 1] comes
        in closed form from the quadratics |l_i(alpha)|^2 = L^2 of the linearised step
        (:func:`closed_form_alpha_1`), repeated from where it stopped over the rest of the
        step (whose linearisation error shrinks quadratically); a trial that inverse
        kinematics finds outside closes a bracket that bisection finishes (at most
        ``iterations`` halvings). The closed form aims at :data:`GUARD_STANDOFF` (10 µm) inside
        the stroke ends, which absorbs the curvature of one sim step's rotation; the returned
        pose is inside, short of the boundary by at most about that standoff (or 1e-7 of the
        step where bisection finishes the job).

        A current pose already outside the stroke (which the guard itself prevents; only a
        pose set from outside can be) cannot be scaled back into it: its full step is returned
        if it does not reduce the smallest margin (it moves toward the interior), else zero.

        Args:
            pose: ``(B, 6)`` current pose [m, S frame, z up; rad].
            step: ``(B, 6)`` intended pose change over the sim step [m; rad].

        Returns:
            ``(scaled_step, activated)``: ``(B, 6)`` the step to take [m; rad] (bit for bit
            ``step`` where not activated), and ``(B,)`` True where ``pose + step`` would have
            put a leg out of its stroke.
        """
        out = np.array(c64(step))
        act = _guard_batch(c64(pose), out, self.hexapod.kinematics, self.settings)
        return out, act


@kernel()
def _legs_of(p: Array, kin: Record, T: Array, l: Array) -> None:  # pragma: no cover
    """Inverse kinematics of the pose ``p`` ``(6,)``: its leg vectors into ``l`` ``(6, 3)``
    (``T`` ``(3, 3)`` scratch)."""
    rotation_cs(np.cos(p[3]), np.sin(p[3]), np.cos(p[4]), np.sin(p[4]), np.cos(p[5]),
                np.sin(p[5]), T)
    leg_vectors_1(p, T, kin, l)


@kernel()
def _margin_of(p: Array, l: Array, kin: Record, ang: Array,
               legs: Array) -> float:  # pragma: no cover - compiled
    """:func:`workspace_margin` of the pose ``p`` with leg vectors ``l`` (``legs`` ``(12,)``
    scratch: lengths, then margins)."""
    leg_lengths_1(l, legs)
    return workspace_margin(p, legs, kin, ang, legs, 6)


@kernel()
def closed_form_alpha_1(p0: Array, st: Array, l0: Array, l1: Array, kin: Record, ang: Array,
                        standoff: float) -> float:  # pragma: no cover - compiled
    """Largest fraction of the step ``st`` ``(6,)`` that keeps ``p0`` ``(6,)`` inside, each
    leg vector taken linear along the step from ``l0`` (of ``p0``) to ``l1`` (of
    ``p0 + st``) — exact for translations; the rotation of one sim step curves the path to
    second order, which the ``standoff`` [m] absorbs and the caller checks by inverse
    kinematics. Angles are linear in the step, so their limits are met exactly."""
    lmax2 = (kin.leg_max - standoff) ** 2
    lmin2 = (kin.leg_min + standoff) ** 2
    alpha = 1.0
    for i in range(6):
        d0 = l1[i, 0] - l0[i, 0]
        d1 = l1[i, 1] - l0[i, 1]
        d2 = l1[i, 2] - l0[i, 2]
        a = d0 * d0 + d1 * d1 + d2 * d2
        b = 2.0 * (l0[i, 0] * d0 + l0[i, 1] * d1 + l0[i, 2] * d2)
        c = l0[i, 0] * l0[i, 0] + l0[i, 1] * l0[i, 1] + l0[i, 2] * l0[i, 2]
        cmax = c - lmax2                      # the exit through L_max is the larger root
        if a + b + cmax > 0.0:
            r = 0.0 if a <= 0.0 else (-b + np.sqrt(max(b * b - 4.0 * a * cmax, 0.0))) / (2.0 * a)
            alpha = min(alpha, min(max(r, 0.0), 1.0))
        cmin = c - lmin2                      # the exit through L_min is the smaller root
        if a + b + cmin < 0.0:
            r = 0.0 if a <= 0.0 else (-b - np.sqrt(max(b * b - 4.0 * a * cmin, 0.0))) / (2.0 * a)
            alpha = min(alpha, min(max(r, 0.0), 1.0))
    for k in range(3):
        th0 = p0[3 + k]
        dth = st[3 + k]
        th1 = th0 + dth
        lim = ang[k]
        if np.abs(th1) > lim:
            r = 0.0
            if dth != 0.0:
                r = ((lim if th1 > 0.0 else -lim) - th0) / dth
                if not np.isfinite(r):
                    r = 0.0
            alpha = min(alpha, min(max(r, 0.0), 1.0))
    return alpha * (1.0 - 1e-9)


@kernel()
def _along(pose: Array, step: Array, alpha: float, out: Array) -> None:  # pragma: no cover
    """``out = pose + alpha step`` (6 entries)."""
    for k in range(6):
        out[k] = pose[k] + alpha * step[k]


@kernel()
def _bracket(pose: Array, step: Array, lo: float, hi: float, first_ok: bool, kin: Record,
             g: Record, s: tuple) -> tuple[float, float, bool]:  # pragma: no cover
    """Up to three closed-form steps from ``lo`` over the rest of the step, each checked by
    inverse kinematics: ``(lo, hi, converged)``. ``s``: the scratch of :func:`guard_1`, whose
    ``l_lo`` holds the leg vectors of ``pose + lo step`` on entry."""
    T, l_lo, l1, l_t, legs, p, rest, q = s
    converged = False
    for _ in range(3):
        _along(pose, step, lo, p)
        for k in range(6):
            rest[k] = (1.0 - lo) * step[k]
        _along(p, rest, 1.0, q)
        _legs_of(q, kin, T, l1)
        more = closed_form_alpha_1(p, rest, l_lo, l1, kin, g.angle_limits,
                                   g.standoff) * (1.0 - lo)
        converged = first_ok and more < 1e-7
        if converged:
            break
        trial = min(lo + more, hi)
        _along(pose, step, trial, p)
        _legs_of(p, kin, T, l_t)
        if _margin_of(p, l_t, kin, g.angle_limits, legs) >= 0.0:
            lo = trial
            l_lo[:, :] = l_t
        else:
            hi = trial
    return lo, hi, converged


GUARD_SCRATCH = 99
"""Length of :func:`guard_1`'s scratch [-]: T (9), three sets of leg vectors (18 each), legs
and margins (12), four poses (6 each)."""


@kernel()
def guard_1(pose: Array, step: Array, l_pose: Array, l_cand: Array, kin: Record, g: Record,
            scratch: Array) -> bool:  # pragma: no cover - compiled
    """One member of :meth:`StrokeGuard.apply` for a step known to leave the workspace:
    scales the step ``step`` ``(6,)`` of the pose ``pose`` ``(6,)`` in place and returns
    True. ``l_pose``, ``l_cand`` ``(6, 3)``: the leg vectors of ``pose`` and of
    ``pose + step`` [m, fixed frame] (the motion base has them). ``scratch``
    ``(GUARD_SCRATCH,)``: its work space (no allocation)."""
    T = scratch[0:9].reshape((3, 3))
    l_lo = scratch[9:27].reshape((6, 3))
    l1 = scratch[27:45].reshape((6, 3))
    l_t = scratch[45:63].reshape((6, 3))
    legs = scratch[63:75]
    tmp = scratch[75:81]
    p = scratch[81:87]
    rest = scratch[87:93]
    q = scratch[93:99]
    ang = g.angle_limits
    lo = closed_form_alpha_1(pose, step, l_pose, l_cand, kin, ang, g.standoff)
    hi = 1.0
    _along(pose, step, lo, p)
    _legs_of(p, kin, T, l_lo)
    first_ok = _margin_of(p, l_lo, kin, ang, legs) >= 0.0
    if not first_ok:
        hi = lo
        lo = 0.0
        l_lo[:, :] = l_pose
    lo, hi, converged = _bracket(pose, step, lo, hi, first_ok, kin, g,
                                 (T, l_lo, l1, l_t, legs, p, rest, q))
    if not converged and hi - lo > 1e-7:
        a, c = lo, hi
        for _ in range(g.iterations):
            mid = 0.5 * (a + c)
            _along(pose, step, mid, p)
            _legs_of(p, kin, T, l_t)
            if _margin_of(p, l_t, kin, ang, legs) >= 0.0:
                a = mid
            else:
                c = mid
            if c - a < 1e-7:
                break
        lo = a
    m0 = _margin_of(pose, l_pose, kin, ang, legs)
    scale = lo
    if m0 < 0.0:
        _along(pose, step, 1.0, tmp)
        scale = 1.0 if _margin_of(tmp, l_cand, kin, ang, legs) >= m0 else 0.0
    for k in range(6):
        step[k] = scale * step[k]
    return True


@kernel((A2, A2, _KINEMATICS, _GUARD))
def _guard_batch(pose: Array, step: Array, kin: np.ndarray,
                 g: np.ndarray) -> BoolArray:  # pragma: no cover - compiled
    n = pose.shape[0]
    act = np.empty(n, dtype=np.bool_)
    scratch = np.empty(GUARD_SCRATCH)
    T = np.empty((3, 3))
    l_pose = np.empty((6, 3))
    l_cand = np.empty((6, 3))
    cand = np.empty(6)
    legs = np.empty(12)
    for b in range(n):
        _along(pose[b], step[b], 1.0, cand)
        _legs_of(cand, kin[0], T, l_cand)
        act[b] = not _margin_of(cand, l_cand, kin[0], g[0].angle_limits, legs) >= 0.0
        if act[b]:
            _legs_of(pose[b], kin[0], T, l_pose)
            guard_1(pose[b], step[b], l_pose, l_cand, kin[0], g[0], scratch)
    return act
