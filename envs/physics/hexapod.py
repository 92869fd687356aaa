"""Kinematics of the synergistic six-post motion system (SPMS), batched.

Sources: seed section 4 (eqs. 8, 9, the reconstructed eq. 16) and Appendix A (eqs. A1-A7);
docs/physics.md §2 and §5.

Frames and units (docs/physics.md §2):

- ``pose`` is ``(B, 6)`` = (x_s, y_s, z_s [m, simulator frame S: x fwd, y right, z UP],
  phi, theta, psi [rad, Euler angles, yaw-pitch-roll order]). The neutral pose is zeros(6).
- Upper attach points A_i,m [m, moving frame], lower attach points B_i [m, fixed frame]; both
  frames x fwd, y right, z down.
- R, the vector from the base centroid to the platform centroid [m, fixed frame], is
  (x_s, y_s, -(z_s + z*)) (seed eq. 16, reconstructed): heave is the one axis whose sign flips
  between S and the fixed frame.
- Leg vectors l_i = T A_i,m - B_i + R [m, fixed frame] (seed eq. 9), lengths |l_i| [m].

Known inconsistency of the source (kept, not "fixed"): with seed Table 3 and z* = 8.33 ft every
neutral leg is 10.60 ft long, not the mid-stroke 11.09 ft the text claims; so the heave travel
that the geometry allows is asymmetric. ``washout-gym seed-check`` computes and prints this.

Every per-step function takes and returns arrays with a leading batch axis B; the per-step ones
(:meth:`Hexapod.leg_vectors`, :meth:`Hexapod.leg_limits`) call per-member compiled (numba)
helpers (:func:`leg_vectors_1`, :func:`leg_limits_1`) in a compiled loop over the batch (no
Python loop over members, legs or axes); the motion base's compiled step calls the same
helpers on a member's fields (:data:`~.motion_base.BASE` records). The geometry is one typed
record, :data:`KINEMATICS`, and "a leg inside its stroke" has one definition,
:func:`leg_margin` (margin >= 0).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from washout_gym.envs.config import HexapodGeometry, SPMSConfig
from washout_gym.envs.config.motion import stroke_margin
from washout_gym.envs.physics.frames import rotation_1
from washout_gym.envs.physics.jit import A1, A2, A3, B1, F8, Record, c64, kernel, records, struct

Array = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
LimitMethod = Literal["exact", "seed"]

METHODS: tuple[str, ...] = ("exact", "seed")
"""Position-limit prediction methods: 'exact' (all six legs against both stroke ends; the
default of the project) and 'seed' (seed Appendix A: the longest leg against L_max and the
shortest against L_min)."""

S_SIGN = np.array([1.0, 1.0, -1.0])
"""dR/ds_k for the translational axes: R = (x_s, y_s, -(z_s + z*)) (seed eq. 16); also the
sign flip between the simulator frame S (z up) and the fixed frame (z down)."""


KINEMATICS = struct([("upper", np.float64, (6, 3)), ("lower", np.float64, (6, 3)),
                     ("neutral_height", np.float64), ("leg_min", np.float64),
                     ("leg_max", np.float64), ("lmin2", np.float64), ("lmax2", np.float64)])
"""The hexapod's geometry as the compiled code takes it (record type; SI, seed Table 3):
upper A_i,m [m, moving frame], lower B_i [m, fixed frame], z* [m], the stroke ends [m] and their
squares [m²]."""

_KINEMATICS = records(KINEMATICS)


class Hexapod:
    """Inverse and forward kinematics and position-limit prediction of a six-post base.

    Args:
        geometry: attach points and stroke (seed Table 3), SI; see
            :class:`~washout_gym.envs.config.HexapodGeometry`.
        position_limits: ``(3,)`` absolute translational limits +-p [m, S frame] of surge,
            sway, heave (seed Table 2). They close every predicted limit, so that a prediction
            is always finite.

    Attributes:
        upper: ``(6, 3)`` A_i,m [m, moving frame]. lower: ``(6, 3)`` B_i [m, fixed frame].
        leg_min, leg_max: stroke ends [m]. neutral_height: z* [m].
        position_limits: ``(3,)`` [m].
    """

    def __init__(self, geometry: HexapodGeometry, position_limits: ArrayLike) -> None:
        self.geometry = geometry
        self.upper = c64(geometry.upper)
        self.lower = c64(geometry.lower)
        if self.upper.shape != (6, 3) or self.lower.shape != (6, 3):
            raise ValueError(f"attach points must be (6, 3); got {self.upper.shape} and "
                             f"{self.lower.shape}")
        self.leg_min = float(geometry.leg_min)
        self.leg_max = float(geometry.leg_max)
        self.neutral_height = float(geometry.neutral_height)
        p = np.asarray(position_limits, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(p)) or np.any(p <= 0.0):
            raise ValueError(f"position_limits must be 3 finite positive numbers [m]; got {p}")
        self.position_limits = c64(p)
        k = np.zeros(1, dtype=KINEMATICS)
        k["upper"], k["lower"], k["neutral_height"] = self.upper, self.lower, self.neutral_height
        k["leg_min"], k["leg_max"] = self.leg_min, self.leg_max
        k["lmin2"], k["lmax2"] = self.leg_min ** 2, self.leg_max ** 2
        self.kinematics = k
        """``(1,)`` the :data:`KINEMATICS` record."""

    @classmethod
    def from_config(cls, spms: SPMSConfig) -> Hexapod:
        """The hexapod of an SPMS config (geometry of Table 3, translational Table 2 limits)."""
        return cls(spms.geometry, np.asarray(spms.limits.position[:3]))

    # -----------------------------------------------------------------------------------------
    # Inverse kinematics (seed eq. 9 / A1)
    # -----------------------------------------------------------------------------------------

    def leg_vectors(self, pose: Array) -> Array:
        """Leg vectors l_i = T A_i,m - B_i + R (seed eq. 9).

        Args:
            pose: ``(B, 6)`` (x_s, y_s, z_s [m, S frame, z up], phi, theta, psi [rad]).

        Returns:
            ``(B, 6, 3)`` l_i [m, fixed frame, z down], leg axis 1, component axis 2.
        """
        return _leg_vectors_batch(c64(pose), self.kinematics)

    def leg_lengths(self, pose: Array) -> Array:
        """Leg lengths |l_i| [m], ``(B, 6)``, of poses ``(B, 6)`` (seed eqs. 9 and A1)."""
        l = self.leg_vectors(pose)
        return np.sqrt((l * l).sum(axis=2))

    def margins(self, lengths: Array) -> Array:
        """Distance of each leg to the nearer stroke end, min(L - L_min, L_max - L) [m]
        (:func:`leg_margin`), shape of ``lengths``; negative = outside the stroke."""
        L = c64(lengths)
        return _leg_margins_flat(L.ravel(), self.leg_min, self.leg_max).reshape(L.shape)

    def in_stroke(self, lengths: Array) -> BoolArray:
        """``(B,)`` True where every leg length ``(B, 6)`` [m] lies in [L_min, L_max]
        (every :func:`leg_margin` >= 0)."""
        return np.all(self.margins(lengths) >= 0.0, axis=-1)

    # -----------------------------------------------------------------------------------------
    # Position-limit prediction (seed Appendix A)
    # -----------------------------------------------------------------------------------------

    def leg_limits(self, pose: Array, method: LimitMethod | str = "exact",
                   legs: Array | None = None) -> tuple[Array, Array]:
        """Leg-limited travel of each translational axis, the other five axes held fixed
        (seed Appendix A), WITHOUT the absolute Table 2 limits.

        Along axis k the leg vector is l_j(d) = l_j + dR/ds_k d, with d = s_k - s_k,now the
        displacement [m, S frame] and dR/ds_k = (1, 1, -1)_k e_k (heave flips sign, eq. 16), so

            |l_j(d)|^2 = d^2 + 2 b_jk d + |l_j|^2,   b_jk = (dR/ds_k)_k l_j,k,

        which is the seed's eq. A3 (s_k^2 + 2 G_j s_k + E_j) shifted to the current
        coordinate: G_j = b_jk - s_k,now and E_j = |l_j|^2 - 2 b_jk s_k,now + s_k,now^2.
        Setting |l_j| = L solves to d = -b_jk +- sqrt(b_jk^2 - |l_j|^2 + L^2).

        Root choice: a root counts only if it is ahead in the direction considered (d >= 0
        for the positive, d <= 0 for the negative direction), and only where the leg leaves
        the stroke there: the larger root of |l_j| = L_max going positive, the smaller going
        negative; the smaller root of |l_j| = L_min going positive, the larger going negative.
        For a pose inside the stroke this is exactly the seed's rule as docs/physics.md §5 states
        it (of the pair of real roots keep the ones ahead, the nearer if both): against L_max
        the roots have opposite signs; against L_min both lie on one side, and the nearer is
        the exit. Imaginary roots are ignored. The limit is the nearest kept root.

        Beyond the seed, for a pose outside the stroke (which the stroke guard prevents): a
        leg already past a stroke end whose length moves further out in the direction
        considered stops the axis where it stands (d = 0); one heading back in limits the axis
        at its next exit.

        Args:
            pose: ``(B, 6)`` (x_s, y_s, z_s [m, S frame, z up], phi, theta, psi [rad]).
            method: 'exact' (all six legs against both L_min and L_max) or 'seed' (the
                longest leg against L_max and the shortest against L_min, eqs. A2-A7).
            legs: the poses' leg vectors ``(B, 6, 3)`` [m, fixed frame, z down] as
                :meth:`leg_vectors` returns them, if already computed; None computes them.

        Returns:
            ``(neg, pos)``, each ``(B, 3)`` [m, S frame]: the coordinate of x_s, y_s, z_s at
            which the axis stops going negative / positive; -inf / +inf where no leg limits it.
        """
        pose = c64(pose)
        seed = _method_is_seed(method)
        l = self.leg_vectors(pose) if legs is None else c64(legs)
        return _leg_limits_batch(pose, l, seed, self.kinematics, np.full(3, np.inf))

    def predict_limits(self, pose: Array, method: LimitMethod | str = "exact",
                       legs: Array | None = None) -> tuple[Array, Array]:
        """Predicted translational position limits (seed Appendix A and section 5).

        The leg-limited travel of :meth:`leg_limits` closed by the absolute Table 2 limit on
        the same side ("the smallest of the three", Appendix A), so the result is finite.

        Args:
            pose: ``(B, 6)`` (x_s, y_s, z_s [m, S frame, z up], phi, theta, psi [rad]).
            method: 'exact' or 'seed' (see :meth:`leg_limits`).
            legs: the poses' leg vectors ``(B, 6, 3)`` [m, fixed frame, z down] as
                :meth:`leg_vectors` returns them, if already computed; None computes them.

        Returns:
            ``(neg, pos)``, each ``(B, 3)`` [m, S frame]: the x_s, y_s, z_s coordinate at which
            the axis stops going negative / positive.
        """
        pose = c64(pose)
        seed = _method_is_seed(method)
        l = self.leg_vectors(pose) if legs is None else c64(legs)
        return _leg_limits_batch(pose, l, seed, self.kinematics, self.position_limits)

    # -----------------------------------------------------------------------------------------
    # Forward kinematics (diagnostics and tests)
    # -----------------------------------------------------------------------------------------

    def forward_kinematics(self, lengths: Array, guess: Array | None = None, *,
                           tol: float = 1e-12, max_iter: int = 50) -> Array:
        """Pose from leg lengths by Newton's method (the inverse of :meth:`leg_lengths`).

        The Jacobian dL/dpose is analytic in the translations (dL_i/ds_k = (dR/ds_k) . l_i /
        L_i) and a central difference in the angles. Not for the per-step path.

        Args:
            lengths: ``(B, 6)`` leg lengths [m].
            guess: ``(B, 6)`` or ``(6,)`` starting pose [m, rad; S frame]; default neutral.
            tol: stop when every |L(pose) - lengths| < tol [m].
            max_iter: Newton iterations at most.

        Returns:
            ``(B, 6)`` pose [m, rad; S frame]. Members that did not converge within
            ``max_iter`` hold their last iterate (check with :meth:`leg_lengths`).
        """
        target = np.atleast_2d(np.asarray(lengths, dtype=np.float64))
        n = target.shape[0]
        pose = (np.zeros((n, 6)) if guess is None
                else np.array(np.broadcast_to(guess, (n, 6)), dtype=np.float64))
        h = 1e-7
        for _ in range(max_iter):
            l = self.leg_vectors(pose)
            L = np.sqrt(np.einsum("bij,bij->bi", l, l))
            res = L - target
            if np.all(np.abs(res) < tol):
                break
            J = np.empty((n, 6, 6))
            J[:, :, :3] = l * S_SIGN / L[:, :, None]
            for k in range(3):  # the three angles; a loop over Jacobian columns, not the batch
                dp = np.zeros(6)
                dp[3 + k] = h
                lp = self.leg_lengths(pose + dp)
                lm = self.leg_lengths(pose - dp)
                J[:, :, 3 + k] = (lp - lm) / (2.0 * h)
            pose = pose - np.linalg.solve(J, res[:, :, None])[:, :, 0]
        return pose

    def neutral_leg_lengths(self) -> Array:
        """Leg lengths [m], ``(6,)``, at the neutral pose zeros(6)."""
        return self.leg_lengths(np.zeros((1, 6)))[0]


def _method_is_seed(method: str) -> bool:
    if method == "exact":
        return False
    if method == "seed":
        return True
    raise ValueError(f"method must be one of {list(METHODS)}; got {method!r}")


@kernel()
def leg_vectors_1(pose: Array, T: Array, kin: Record, l: Array) -> None:  # pragma: no cover
    """One member of :meth:`Hexapod.leg_vectors`: writes l_i = T A_i,m - B_i + R into ``l``
    ``(6, 3)`` [m, fixed frame], from ``pose`` ``(6,)`` and its rotation ``T`` ``(3, 3)``."""
    upper, lower = kin.upper, kin.lower
    r0, r1, r2 = pose[0], pose[1], -pose[2] - kin.neutral_height   # R (seed eq. 16)
    for i in range(6):
        u0, u1, u2 = upper[i, 0], upper[i, 1], upper[i, 2]
        l[i, 0] = (T[0, 0] * u0 + T[0, 1] * u1 + T[0, 2] * u2) - lower[i, 0] + r0
        l[i, 1] = (T[1, 0] * u0 + T[1, 1] * u1 + T[1, 2] * u2) - lower[i, 1] + r1
        l[i, 2] = (T[2, 0] * u0 + T[2, 1] * u1 + T[2, 2] * u2) - lower[i, 2] + r2


@kernel()
def leg_lengths_1(l: Array, out: Array) -> None:  # pragma: no cover - compiled
    """|l_i| [m] of one member's leg vectors ``l`` ``(6, 3)`` into ``out`` ``(6,)``."""
    for i in range(6):
        out[i] = np.sqrt(l[i, 0] * l[i, 0] + l[i, 1] * l[i, 1] + l[i, 2] * l[i, 2])


leg_margin = kernel()(stroke_margin)
"""Distance [m] of a leg of ``length`` to the nearer stroke end, min(L - L_min, L_max - L):
:func:`washout_gym.envs.config.motion.stroke_margin` (the one definition of "inside the
stroke", >= 0), compiled."""


@kernel((A1, F8, F8))
def _leg_margins_flat(L: Array, leg_min: float, leg_max: float) -> Array:  # pragma: no cover
    out = np.empty(L.shape[0])
    for i in range(L.shape[0]):
        out[i] = leg_margin(L[i], leg_min, leg_max)
    return out


@kernel((A2, _KINEMATICS))
def _leg_vectors_batch(pose: Array, kin: np.ndarray) -> Array:  # pragma: no cover - compiled
    n = pose.shape[0]
    l = np.empty((n, 6, 3))
    T = np.empty((1, 3, 3))
    for b in range(n):
        rotation_1(pose[b, 3], pose[b, 4], pose[b, 5], T, 0)
        leg_vectors_1(pose[b], T[0], kin[0], l[b])
    return l


@kernel()
def _exit_upper(b: float, c: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """Exits ``(neg, pos)`` [m] of one leg and axis against L_max, from d² + 2 b d + c = 0
    (c = |l|² - L_max²; :meth:`Hexapod.leg_limits`).

    Inside the stroke (c < 0) the roots -b - s < 0 < -b + s (s = sqrt(b² - c) > |b|) have
    opposite signs; the one whose two terms have the same sign is formed directly, the other
    cancellation-free from the product of the roots, c: for b >= 0, -(s + b) and -c/(s + b);
    for b < 0, c/(s - b) and s - b. Outside (c >= 0), :func:`_exit_general`.
    """
    if c < 0.0:
        s = np.sqrt(b * b - c)
        if b >= 0.0:
            return -(s + b), -c / (s + b)
        return c / (s - b), s - b
    return _exit_general(b, c, True)


@kernel()
def _exit_lower(b: float, c: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """Exits ``(neg, pos)`` [m] of one leg and axis against L_min (c = |l|² - L_min²).

    Inside the stroke (c > 0) both real roots have the sign of -b; the nearer, c/(s + |b|) in
    magnitude, is the exit in that direction only; -inf / +inf elsewhere. Outside,
    :func:`_exit_general`.
    """
    if c > 0.0:
        disc = b * b - c
        if disc < 0.0:
            return -np.inf, np.inf
        s = np.sqrt(disc)
        t = c / (s + np.abs(b) + 1e-300)   # 1e-300: b = 0 with disc = 0 is excluded below
        return (-t if b > 0.0 else -np.inf), (t if b < 0.0 else np.inf)
    return _exit_general(b, c, False)


@kernel()
def _exit_general(b: float, c: float, upper: bool) -> tuple[float, float]:  # pragma: no cover
    """Stroke-exit displacements ``(neg, pos)`` [m] along an axis from d² + 2 b d + c = 0, for
    any pose (also outside the stroke).

    ``b``: half the linear coefficient [m]; ``c``: |l|² - L² [m²] at the current pose;
    ``upper``: True for the L_max end (the stroke side is between the roots), False for the
    L_min end (the too-short side is between the roots). ``neg`` <= 0, ``pos`` >= 0; -inf /
    +inf where there is none; a leg already outside whose length moves further out blocks the
    axis where it stands (0).
    """
    disc = b * b - c
    real = disc >= 0.0
    sq = np.sqrt(disc) if real else 0.0
    # Cancellation-free roots (product of the roots is c): the small root keeps its sign
    # when the leg is close to the stroke end, which the limiter relies on.
    q = -(b + (sq if b >= 0.0 else -sq))
    r2 = c / q if q != 0.0 else 0.0
    lo, hi = min(q, r2), max(q, r2)
    if upper:
        r_pos, r_neg = hi, lo
        outside = c > 0.0                       # longer than L_max already
        worse_pos, worse_neg = b >= 0.0, b <= 0.0   # d|l|^2/dd = 2b at d = 0
    else:
        r_pos, r_neg = lo, hi
        outside = c < 0.0                       # shorter than L_min already
        worse_pos, worse_neg = b < 0.0, b > 0.0
    pos = r_pos if (real and r_pos >= 0.0) else np.inf
    neg = r_neg if (real and r_neg <= 0.0) else -np.inf
    if outside and worse_pos:
        pos = 0.0
    if outside and worse_neg:
        neg = 0.0
    return neg, pos


LIMIT_SCRATCH = 6 + 5 * 18
"""Scratch floats :func:`leg_limits_1` needs: the six squared leg lengths, then five lanes of
the 18 leg-axis pairs (:func:`_exact_exits_inside`)."""


@kernel()
def _exact_exits_inside(l: Array, kin: Record, w: Array) -> bool:  # pragma: no cover
    """The exact method's exits of every leg-axis pair at once, where every leg lies strictly
    inside its stroke (L_min < |l_i| < L_max, the common case): returns False, with nothing
    computed, where one does not (or a length is not finite), for the caller's leg-by-leg loop.

    ``w`` (:data:`LIMIT_SCRATCH`): the squared leg lengths in ``w[:6]`` (set by the caller);
    on return lane ``j = 3 i + k`` (leg i, axis k) of ``w[6 + 18 q:]`` holds, for q = 3 and
    4, the pair's tighter negative and positive exit of the two stroke ends. The arithmetic
    is :func:`_exit_upper`'s and :func:`_exit_lower`'s inside branches operation for operation
    (a select where they branch; ``-c / (s + b)`` as ``-(c / (s + |b|))``, ``s - b`` as ``s +
    |b|`` for b < 0: the same IEEE results), written as one loop over the 18 lanes, which the
    compiler turns into vector square roots and divisions (correctly rounded, as the scalar
    ones: bit for bit the loop's results; ``tests/test_hexapod.py`` compares them)."""
    lmin2, lmax2 = kin.lmin2, kin.lmax2
    for i in range(6):
        if not (w[i] - lmax2 < 0.0 and w[i] - lmin2 > 0.0):
            return False
    for i in range(6):                  # lanes: b = dl_i²/dd_k / 2 (heave flips), |l_i|²
        for k in range(3):
            j = 3 * i + k
            w[6 + j] = (-1.0 if k == 2 else 1.0) * l[i, k]
            w[24 + j] = w[i]
    for j in range(18):
        b = w[6 + j]
        ab = np.abs(b)
        bb = b * b
        cu = w[24 + j] - lmax2          # < 0: inside L_max
        cl = w[24 + j] - lmin2          # > 0: longer than L_min
        den = np.sqrt(bb - cu) + ab
        q = cu / den
        nu = -den if b >= 0.0 else q
        pu = -q if b >= 0.0 else den
        disc = bb - cl
        t = cl / (np.sqrt(disc) + ab + 1e-300)
        nl = -t if (b > 0.0 and disc >= 0.0) else -np.inf
        pl = t if (b < 0.0 and disc >= 0.0) else np.inf
        w[60 + j] = max(nu, nl)
        w[78 + j] = min(pu, pl)
    return True


@kernel()
def leg_limits_1(pose: Array, l: Array, seed: bool, kin: Record, closing: Array, out: Array,
                 col_neg: int, col_pos: int, len2: Array) -> None:  # pragma: no cover
    """One member of :meth:`Hexapod.leg_limits` / :meth:`Hexapod.predict_limits`.

    ``pose`` ``(6,)``, its leg vectors ``l`` ``(6, 3)`` [m, fixed frame]; ``seed``: the seed's
    method (longest leg against L_max, shortest against L_min) instead of the exact one;
    ``closing`` ``(>= 3,)`` [m]: the absolute limits that close the result (+inf for none).
    Writes the x_s, y_s, z_s coordinates at which each axis stops into ``out[col_neg + k]``
    and ``out[col_pos + k]`` [m, S frame]. ``len2`` ``(>= LIMIT_SCRATCH,)``: scratch, the
    squared leg lengths [m²] first.
    """
    lmin2, lmax2 = kin.lmin2, kin.lmax2
    for i in range(6):
        len2[i] = l[i, 0] * l[i, 0] + l[i, 1] * l[i, 1] + l[i, 2] * l[i, 2]
    if not seed and _exact_exits_inside(l, kin, len2):
        for k in range(3):
            d_neg, d_pos = len2[60 + k], len2[78 + k]
            for i in range(1, 6):
                d_neg = max(d_neg, len2[60 + 3 * i + k])
                d_pos = min(d_pos, len2[78 + 3 * i + k])
            out[col_neg + k] = max(pose[k] + d_neg, -closing[k])
            out[col_pos + k] = min(pose[k] + d_pos, closing[k])
        return
    j_hi, j_lo = 0, 0                       # longest (eq. A2) and shortest (eq. A6) leg
    for i in range(1, 6):
        if len2[i] > len2[j_hi]:
            j_hi = i
        if len2[i] < len2[j_lo]:
            j_lo = i
    for k in range(3):
        sign = -1.0 if k == 2 else 1.0      # dR/ds_k: heave flips sign (eq. 16)
        d_neg, d_pos = -np.inf, np.inf
        for i in range(6):
            if not seed or i == j_hi:
                nx, px = _exit_upper(sign * l[i, k], len2[i] - lmax2)
                d_neg, d_pos = max(d_neg, nx), min(d_pos, px)
            if not seed or i == j_lo:
                nn, pn = _exit_lower(sign * l[i, k], len2[i] - lmin2)
                d_neg, d_pos = max(d_neg, nn), min(d_pos, pn)
        out[col_neg + k] = max(pose[k] + d_neg, -closing[k])
        out[col_pos + k] = min(pose[k] + d_pos, closing[k])


@kernel((A2, A3, B1, _KINEMATICS, A1))
def _leg_limits_batch(pose: Array, l: Array, seed: bool, kin: np.ndarray,
                      closing: Array) -> tuple[Array, Array]:  # pragma: no cover - compiled
    n = pose.shape[0]
    out = np.empty((n, 6))
    len2 = np.empty(LIMIT_SCRATCH)
    for b in range(n):
        leg_limits_1(pose[b], l[b], seed, kin[0], closing, out[b], 0, 3, len2)
    return out[:, :3].copy(), out[:, 3:].copy()
