"""Command limiting of the SPMS emulation (seed section 5, Figure 10, Appendix B; SPEC section 5).

Per sim step, per axis, in this order (the caller, :mod:`.motion_base`, chains
them):

1. position limits: translational ones predicted from the leg lengths
   (:meth:`Hexapod.predict_limits <washout_gym.envs.physics.hexapod.Hexapod.predict_limits>`, seed
   Appendix A), angular ones fixed (seed Table 2) -- :class:`SPMSLimits`;
2. position-velocity parabolic limiting (seed Appendix B) -- :func:`parabolic_velocity_limit`;
3. acceleration limiting with the lower of the two bases' acceleration limits (seed section 5)
   -- :func:`acceleration_limit`, :func:`lower_acceleration_limits`;
4. beyond the seed, the stroke guard: the step actually taken is scaled back so that no leg
   leaves its stroke -- :class:`StrokeGuard`.

Layout: axis arrays are ``(B, 6)`` in the order x, y, z [m, m/s, m/s²; simulator frame S: x fwd,
y right, z UP], roll, pitch, yaw [rad, rad/s, rad/s²; Euler angles phi, theta, psi and their
rates], or anything broadcastable to that (e.g. ``(6,)`` limits).

Each rule is one per-axis compiled (numba) function (:func:`parabolic_limit_1`,
:func:`acceleration_limit_1`, :func:`inside_1`); the public functions apply it elementwise over
broadcast arrays, and the motion base's fused step calls it directly (one implementation).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from washout_gym.envs.config import AxisLimits
from washout_gym.envs.physics.frames import rotation_1
from washout_gym.envs.physics.hexapod import Hexapod, LimitMethod, leg_lengths_1, leg_vectors_1
from washout_gym.envs.physics.jit import A1, A2, F8, I8, c64

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

GUARD_ITERATIONS = 20

GUARD_STANDOFF = 1e-5
"""How far inside the stroke ends the guard's closed form aims [m] (10 µm): it absorbs the
curvature of one sim step's rotation, so the first estimate is almost always inside."""
"""Bisection steps of :class:`StrokeGuard`: 2^-20 < 1e-6, the precision of the scale factor."""


@numba.njit(cache=True)
def parabolic_limit_1(x: float, v_cmd: float, p_neg: float, p_pos: float, v_l: float,
                      a_l: float) -> float:  # pragma: no cover - compiled
    """One axis of :func:`parabolic_velocity_limit`: the limited command [m/s or rad/s]."""
    two_a = 2.0 * a_l
    room_pos = max(p_pos - x, 0.0)
    room_neg = max(x - p_neg, 0.0)
    v_pos = min(v_l, np.sqrt(two_a * room_pos))
    v_neg = min(v_l, np.sqrt(two_a * room_neg))
    return min(max(v_cmd, -v_neg), v_pos)


@numba.njit(cache=True)
def acceleration_limit_1(v_cmd: float, v_prev: float, a_l: float,
                         dt: float) -> float:  # pragma: no cover - compiled
    """One axis of :func:`acceleration_limit`: the limited command [m/s or rad/s]."""
    dv = a_l * dt
    return min(max(v_cmd, v_prev - dv), v_prev + dv)


@numba.njit(cache=True)
def inside_1(pose: Array, legs: Array, leg_min: float, leg_max: float,
             angle_limits: Array) -> bool:  # pragma: no cover - compiled
    """One member of :meth:`StrokeGuard.inside`: every leg length ``(6,)`` [m] in
    [leg_min, leg_max] and every angle of ``pose`` ``(6,)`` within ``angle_limits`` [rad]."""
    for i in range(6):
        if not (legs[i] >= leg_min and legs[i] <= leg_max):
            return False
    for k in range(3):
        if not (np.abs(pose[3 + k]) <= angle_limits[k]):
            return False
    return True


@numba.njit((A1, A1, A1, A1, A1, A1), cache=True)
def _parabolic_flat(x: Array, v: Array, pn: Array, pp: Array, vl: Array,
                    al: Array) -> Array:  # pragma: no cover - compiled
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = parabolic_limit_1(x[i], v[i], pn[i], pp[i], vl[i], al[i])
    return out


@numba.njit((A1, A1, A1, F8), cache=True)
def _acceleration_flat(v: Array, vp: Array, al: Array,
                       dt: float) -> Array:  # pragma: no cover - compiled
    out = np.empty(v.size)
    for i in range(v.size):
        out[i] = acceleration_limit_1(v[i], vp[i], al[i], dt)
    return out


@numba.njit((A2, A2, F8, F8, A1), cache=True)
def _inside_batch(pose: Array, legs: Array, leg_min: float, leg_max: float,
                  angle_limits: Array) -> NDArray[np.bool_]:  # pragma: no cover - compiled
    out = np.empty(pose.shape[0], dtype=np.bool_)
    for b in range(pose.shape[0]):
        out[b] = inside_1(pose[b], legs[b], leg_min, leg_max, angle_limits)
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
        p: position limit magnitude [m or rad]. v_l: velocity limit [m/s or rad/s] > 0.
        a_l: acceleration limit [m/s² or rad/s²] > 0. Broadcastable arrays.
    """
    p = np.asarray(p, dtype=np.float64)
    v_l = np.asarray(v_l, dtype=np.float64)
    return p - v_l * v_l / (2.0 * np.asarray(a_l, dtype=np.float64))


def parabolic_velocity_limit(x: ArrayLike, v_cmd: ArrayLike, p_neg: ArrayLike,
                             p_pos: ArrayLike, v_l: ArrayLike, a_l: ArrayLike
                             ) -> tuple[Array, BoolArray]:
    """Position-velocity parabolic limiting of a velocity command (seed Appendix B, eqs.
    B15-B21; SPEC section 5).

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
        p_neg, p_pos: position limits on the negative / positive side [m, S frame, or rad]
            (signed coordinates; p_neg < 0 < p_pos usually).
        v_l: velocity limit [m/s or rad/s] > 0. a_l: acceleration limit [m/s² or rad/s²] > 0.
        All broadcastable to a common shape, typically ``(B, 6)``.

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
            :func:`lower_acceleration_limits`). dt: sim step [s] > 0.

    Returns:
        ``(v, hit)``: the limited command and a bool mask, True where it was clipped. An
        unclipped entry is returned bit for bit.
    """
    shape, (v_, vp, al) = _flat(v_cmd, v_prev, a_l)
    v = _acceleration_flat(v_, vp, al, float(dt)).reshape(shape)
    return v, v != v_.reshape(shape)


class SPMSLimits:
    """Per-axis position limits of the SPMS emulation, ``(B, 6)`` (seed section 5, Figure 10).

    Translations: predicted from the current pose by ``hexapod.predict_limits(pose, method)``
    (seed Appendix A; Table 2 included). Rotations: fixed +-Table 2 (the seed makes no
    prediction for them).

    Args:
        hexapod: the kinematics. limits: the SPMS axis limits (seed Table 2), SI.
        method: 'exact' (default) or 'seed'.
    """

    def __init__(self, hexapod: Hexapod, limits: AxisLimits,
                 method: LimitMethod | str = "exact") -> None:
        self.hexapod = hexapod
        self.method = method
        self.angular = np.asarray(limits.position[3:], dtype=np.float64)   # (3,) [rad]

    def __call__(self, pose: Array) -> tuple[Array, Array]:
        """``(neg, pos)``, each ``(B, 6)`` [m, S frame; rad], for poses ``(B, 6)``."""
        tneg, tpos = self.hexapod.predict_limits(pose, self.method)
        n = tneg.shape[0]
        neg = np.empty((n, 6))
        pos = np.empty((n, 6))
        neg[:, :3] = tneg
        pos[:, :3] = tpos
        neg[:, 3:] = -self.angular
        pos[:, 3:] = self.angular
        return neg, pos


class StrokeGuard:
    """Last-line stroke protection (beyond the seed; SPEC section 5, "Stroke guard").

    Each axis's predicted limit assumes the other five stand still, so combined motion can
    still carry a leg out of [L_min, L_max]. :meth:`apply` checks the next pose by inverse
    kinematics and scales the whole 6-axis step back when it would.

    It also keeps the attitude inside the fixed angular limits (``angle_limits``, seed
    Table 2): the servo's lag can carry an angle a little past the point where the parabolic
    envelope stopped its command, and a real motion base's safety monitor guards both.

    Args:
        hexapod: the kinematics whose stroke is guarded.
        angle_limits: ``(3,)`` +- limits of phi, theta, psi [rad]; None = legs only.
    """

    def __init__(self, hexapod: Hexapod, iterations: int = GUARD_ITERATIONS,
                 angle_limits: ArrayLike | None = None) -> None:
        self.hexapod = hexapod
        self.iterations = int(iterations)
        self.angle_limits = (np.full(3, np.inf) if angle_limits is None
                             else c64(angle_limits))

    def inside(self, pose: Array, lengths: Array | None = None) -> BoolArray:
        """``(B,)`` True where every leg is in its stroke and every angle inside its limit."""
        hx = self.hexapod
        pose = c64(pose)
        legs = hx.leg_lengths(pose) if lengths is None else lengths
        return _inside_batch(pose, c64(legs), hx.leg_min, hx.leg_max, self.angle_limits)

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
        hx = self.hexapod
        return _guard_batch(c64(pose), c64(step), hx.upper, hx.lower, hx.neutral_height,
                            hx.leg_min, hx.leg_max, self.angle_limits, GUARD_STANDOFF,
                            self.iterations)


@numba.njit(cache=True)
def _pose_margin_1(pose: Array, upper: Array, lower: Array, z_star: float, leg_min: float,
                   leg_max: float, ang: Array, T: Array, l: Array,
                   legs: Array) -> float:  # pragma: no cover - compiled
    """Smallest margin of one pose ``(6,)``: to the stroke ends [m] and to the angular limits
    [rad] (negative = outside). T, l, legs: scratch ``(3, 3)``, ``(6, 3)``, ``(6,)``."""
    rotation_1(pose[3], pose[4], pose[5], T)
    leg_vectors_1(pose, T, upper, lower, z_star, l)
    leg_lengths_1(l, legs)
    m = np.inf
    for i in range(6):
        m = min(m, legs[i] - leg_min, leg_max - legs[i])
    for k in range(3):
        m = min(m, ang[k] - np.abs(pose[3 + k]))
    return m


@numba.njit(cache=True)
def closed_form_alpha_1(p0: Array, st: Array, upper: Array, lower: Array, z_star: float,
                        leg_min: float, leg_max: float, ang: Array, standoff: float,
                        T: Array, l0: Array, l1: Array,
                        tmp: Array) -> float:  # pragma: no cover - compiled
    """Largest fraction of the step ``st`` that keeps ``p0`` inside, each leg vector taken
    linear along the step (exact for translations; the rotation of one sim step curves the
    path to second order, which the ``standoff`` [m] absorbs and the caller checks by inverse
    kinematics). Angles are linear in the step, so their limits are met exactly."""
    rotation_1(p0[3], p0[4], p0[5], T)
    leg_vectors_1(p0, T, upper, lower, z_star, l0)
    for k in range(6):
        tmp[k] = p0[k] + st[k]
    rotation_1(tmp[3], tmp[4], tmp[5], T)
    leg_vectors_1(tmp, T, upper, lower, z_star, l1)
    lmax2 = (leg_max - standoff) ** 2
    lmin2 = (leg_min + standoff) ** 2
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


@numba.njit(cache=True)
def guard_1(pose: Array, step: Array, upper: Array, lower: Array, z_star: float,
            leg_min: float, leg_max: float, ang: Array, standoff: float, iterations: int,
            out: Array) -> bool:  # pragma: no cover - compiled
    """One member of :meth:`StrokeGuard.apply`: writes the step to take into ``out`` ``(6,)``
    and returns whether the guard scaled it."""
    T = np.empty((3, 3))
    l0 = np.empty((6, 3))
    l1 = np.empty((6, 3))
    legs = np.empty(6)
    tmp = np.empty(6)
    p = np.empty(6)
    rest = np.empty(6)
    for k in range(6):
        tmp[k] = pose[k] + step[k]
    if _pose_margin_1(tmp, upper, lower, z_star, leg_min, leg_max, ang, T, l0, legs) >= 0.0:
        for k in range(6):
            out[k] = step[k]
        return False
    lo = closed_form_alpha_1(pose, step, upper, lower, z_star, leg_min, leg_max, ang,
                             standoff, T, l0, l1, tmp)
    hi = 1.0
    for k in range(6):
        p[k] = pose[k] + lo * step[k]
    first_ok = _pose_margin_1(p, upper, lower, z_star, leg_min, leg_max, ang, T, l0,
                              legs) >= 0.0
    if not first_ok:
        hi = lo
        lo = 0.0
    converged = False
    for _ in range(3):
        for k in range(6):
            p[k] = pose[k] + lo * step[k]
            rest[k] = (1.0 - lo) * step[k]
        more = closed_form_alpha_1(p, rest, upper, lower, z_star, leg_min, leg_max, ang,
                                   standoff, T, l0, l1, tmp) * (1.0 - lo)
        converged = first_ok and more < 1e-7
        if converged:
            break
        trial = min(lo + more, hi)
        for k in range(6):
            p[k] = pose[k] + trial * step[k]
        if _pose_margin_1(p, upper, lower, z_star, leg_min, leg_max, ang, T, l0, legs) >= 0.0:
            lo = trial
        else:
            hi = trial
    if not converged and hi - lo > 1e-7:
        a, b = lo, hi
        for _ in range(iterations):
            mid = 0.5 * (a + b)
            for k in range(6):
                p[k] = pose[k] + mid * step[k]
            if _pose_margin_1(p, upper, lower, z_star, leg_min, leg_max, ang, T, l0,
                              legs) >= 0.0:
                a = mid
            else:
                b = mid
            if b - a < 1e-7:
                break
        lo = a
    m0 = _pose_margin_1(pose, upper, lower, z_star, leg_min, leg_max, ang, T, l0, legs)
    if m0 < 0.0:
        for k in range(6):
            tmp[k] = pose[k] + step[k]
        m1 = _pose_margin_1(tmp, upper, lower, z_star, leg_min, leg_max, ang, T, l0, legs)
        scale = 1.0 if m1 >= m0 else 0.0
    else:
        scale = lo
    for k in range(6):
        out[k] = scale * step[k]
    return True


@numba.njit((A2, A2, A2, A2, F8, F8, F8, A1, F8, I8), cache=True)
def _guard_batch(pose: Array, step: Array, upper: Array, lower: Array, z_star: float,
                 leg_min: float, leg_max: float, ang: Array, standoff: float,
                 iterations: int) -> tuple[Array, BoolArray]:  # pragma: no cover - compiled
    n = pose.shape[0]
    out = np.empty((n, 6))
    act = np.empty(n, dtype=np.bool_)
    for b in range(n):
        act[b] = guard_1(pose[b], step[b], upper, lower, z_star, leg_min, leg_max, ang,
                         standoff, iterations, out[b])
    return out, act
