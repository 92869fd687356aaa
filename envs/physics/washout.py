"""The FSAA classical washout, batched (seed section 3 and Figure 5; docs/physics.md §2-4).

Input, per batch member and sim step: the aircraft's specific force ``f_ac`` [m/s², aircraft
body axes, z down, gravity included: (0, 0, -g) at rest and level] and angular rate
``omega_ac`` = (p, q, r) [rad/s, body axes] at the pilot station, and the current cab pose
(x_s, y_s, z_s [m, simulator frame S: x fwd, y right, z UP], phi, theta, psi [rad]).
Output: the desired cab velocity commands (x', y', z' [m/s, frame S]; phi', theta', psi'
[rad/s, Euler rates]) that go to the motion-base limiter (docs/physics.md §5).

The chain, one step (Figure 5; every choice the seed leaves open is marked *choice*):

1. Translational high-pass (docs/physics.md §4): ``u = f_ac`` with gravity removed from z,
   ``u_z = f_z + g`` (the z cue is the acceleration, not the 1 g the pilot always feels);
   ``a_hp,j = K_j s² / (s² + 2ζ_j ω_j s + ω_j²) u_j`` for j = x, y, z.
2. Rotational high-pass: ``ω_hp = K_r s / (s + ω_r) ω_ac`` per body axis (first order, the
   default of docs/physics.md §4.3), then body rates -> Euler rates of the cab with the *measured
   cab attitude* (:func:`frames.body_rates_to_euler_rates`; seed: "gimbal angle transformation
   from aircraft body axes to simulator cab axes").
3. Coordination (seed section 3: "the forward and side forces resulting from washed out high
   frequency rotational rates are subtracted from the high frequency translational cues"):
   the high-frequency (non-tilt) cab attitude ``ν = (φ_hp, θ_hp, ψ_hp)`` is kept as a state,
   and the static specific force it creates, ``c_x = g sin θ_hp``,
   ``c_y = −g sin φ_hp cos θ_hp`` (a cab at rest with pitch θ feels ``f_x = +g sin θ`` and
   with roll φ feels ``f_y = −g sin φ cos θ``; docs/physics.md §2, f = a − g), is subtracted from
   the translational cue *through the same surge/sway high-pass* (unit gain, ω_j, ζ_j):
   ``a_c,j = a_hp,j − HP2_j(c_j)``. *choice*: subtracting ``c_j`` after the high-pass, as a
   literal reading of "subtracted from the high frequency cue" allows, leaves its low
   frequencies in the integrators, and double integration walks the cab to its stops
   (measured: a 3 deg/s roll-rate sinusoid alone drove sway to 1.8 m on the FSAA); through
   the high-pass it is washed out like any translational cue. ``ν`` enters with one sim step
   of delay (the bank runs all channels at once). No heave coordination, none for yaw
   (seed section 3).
   *choice*: ``ν`` integrates the high-passed Euler rates *with the same leak k_p,r that the
   angular drift compensation applies to the cab*, ``ν' = ω_hp,Euler − k_p,r ν``, so that
   ``ν`` is the non-tilt attitude the cab is actually commanded to (docs/physics.md §4.5: "the
   non-tilt part of the cab attitude"). A pure integral would not return to zero after a
   sustained rate (a first-order high-pass on rate leaves a constant angle K r/ω_r) while the
   cab does, and the coordination term would then push a constant false acceleration into the
   surge/sway integrators for ever. *choice*: the exact static ``sin`` form rather than
   ``g θ``; the two agree to 0.1 % below 3 deg.
4. Washed-out velocity (docs/physics.md §4): ``v_wo = ∫ a_c dt`` [m/s, aircraft body axes], then
   to frame S: ``v_S = flip_z(T(cab attitude) v_wo)`` (docs/physics.md §2: T takes body
   components to the z-down fixed frame; S is z up).
5. Translational drift compensation (docs/physics.md §4, position feedback):
   ``v_cmd,j = v_S,j − k_p,j x_s,j`` with the measured cab position [m, frame S].
   *Note*: the seed applies this after limiting ("the outgoing velocity is then
   compensated"); here it is part of the washout command, as docs/physics.md §4 writes it. A
   limiter that wants the seed's order can add ``k_p x_s`` back before limiting.
6. Residual tilt (docs/physics.md §4, surge↔pitch and sway↔roll only): ``f_lp = K_t ω_t² / (s² +
   2ζ_t ω_t s + ω_t²) f_ac`` on the x and y components as given (at rest they are zero; gravity is
   only in z); targets ``θ_tilt = asin(clip(f_lp,x / g, −1, 1))``,
   ``φ_tilt = −asin(clip(f_lp,y / g, −1, 1))`` (so that the tilted cab at rest feels
   ``+f_lp``); the tilt state follows its target at a rate limited to ``±tilt_rate_max``
   without overshoot: ``rate = clip((target − tilt)/dt, ±max)``, ``tilt += rate dt``; the rate
   is added to the roll and pitch Euler-rate commands.
7. Angular drift compensation: ``rate_cmd −= k_p,r (cab angle − (φ_tilt, θ_tilt, 0))`` with the
   tilt at the start of the step (the one the measured pose should have reached), so the
   feedback washes out only the non-tilt attitude and leaves the tilt alone.

Discretisation: the filters are Tustin on physical states (:mod:`washout_gym.envs.physics.filters`,
all 8 channels in one bank), and the integrators of steps 3 and 4 use the trapezoidal rule
too, so the whole translational path is the Tustin image of ``K s/(s² + 2ζωs + ω²)``. The
tilt rate limiter is an exact discrete rule. A member's state, coefficients and parameters are
one typed record, :data:`WASHOUT`; one member's step is the compiled :func:`washout_step_1`, which
the core's compiled sim step calls and :meth:`FSAAWashout.step` loops over a batch. Parameters
(:data:`config.PARAM_NAMES` order) may change between any two steps; every state carries
over; the discrete coefficients of a parameter change are computed by the compiled
:func:`set_params_1`, once per change and only for the members that changed. At rest and level
with the cab at neutral (f = (0, 0, −g), ω = 0), every command is exactly zero.

Sources: seed (NASA-Ames, 1977) section 3 and Figure 5; docs/physics.md §2-4; classical washout
as in Reid & Nahon (1985, UTIAS Report 296).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from washout_gym.envs.config import PARAM_INDEX, PARAM_NAMES
from washout_gym.envs.physics.filters import (
    IndexLike,
    batch_index,
    discretise_2,
    filter2_step,
    member_indices,
)
from washout_gym.envs.physics.frames import body_rates_cs, euler_rates_cs
from washout_gym.envs.physics.jit import A2, F8, I1, Record, c64, kernel, records, struct
from washout_gym.envs.util.units import G0

Array = NDArray[np.float64]

__all__ = ["FSAAWashout", "WashoutCommand", "WASHOUT", "SCHEMES", "N_PARAMS", "washout_step_1",
           "set_params_1"]

N_PARAMS = len(PARAM_NAMES)


def _ix(*names: str) -> NDArray[np.intp]:
    return np.array([PARAM_INDEX[n] for n in names], dtype=np.intp)


_TRANS = ("x", "y", "z")
_ROT = ("roll", "pitch", "yaw")
_I_GAIN_T, _I_OMEGA_T, _I_ZETA_T, _I_KP_T = (
    _ix(*(f"{k}_{a}" for a in _TRANS)) for k in ("gain", "omega", "zeta", "kp"))
_I_GAIN_R, _I_OMEGA_R, _I_KP_R = (_ix(*(f"{k}_{a}" for a in _ROT))
                                  for k in ("gain", "omega", "kp"))
_I_TILT = _ix("gain_tilt", "omega_tilt", "zeta_tilt", "tilt_rate_max")

_POSITIVE = np.concatenate([_I_OMEGA_T, _I_ZETA_T, _I_OMEGA_R, _I_TILT[1:3]])
_NONNEG = np.concatenate([_I_KP_T, _I_KP_R, _I_TILT[3:]])

# Parameter indices as compile-time constants of the kernels.
_GX, _WX, _ZX, _KX = (int(a[0]) for a in (_I_GAIN_T, _I_OMEGA_T, _I_ZETA_T, _I_KP_T))
_GR, _WR, _KR = (int(a[0]) for a in (_I_GAIN_R, _I_OMEGA_R, _I_KP_R))
_GT, _WT, _ZT, _RT = (int(i) for i in _I_TILT)
assert all(np.array_equal(a, a[0] + np.arange(3)) for a in
           (_I_GAIN_T, _I_OMEGA_T, _I_ZETA_T, _I_KP_T, _I_GAIN_R, _I_OMEGA_R, _I_KP_R))

# Channels of the one filter bank: translational HP2 (0-2), rotational HP1 padded to order 2
# (3-5), tilt LP2 (6-7), and the coordination term through the surge/sway HP2 (8-9, unit gain).
_N_CH = 10

# Columns of the packed per-member state (B, 14) and coefficients (B, 14) of the kernel.
_S_NU, _S_RATE, _S_VWO, _S_APREV, _S_TILT, _N_STATE = 0, 3, 6, 9, 12, 14
_K_KPT, _K_KPR, _K_TMAX, _K_TMIN, _K_NUA, _K_NUB, _N_COEF = 0, 3, 6, 7, 8, 11, 14


SCHEMES: tuple[str, ...] = ("exact", "seed")
"""The translational schemes (module docstring, docs/physics.md §4.7): ``exact`` (specific
force to the fixed frame with the cab attitude, gravity added there, high-passed and integrated
there, for the pilot's head) and ``seed`` (the seed's small-angle scheme: gravity removed in
body z, body-axis accelerations high-passed and integrated, then rotated)."""

_EXACT, _SEED = 0, 1

WASHOUT = struct([("coef", np.float64, (9, _N_CH)), ("xu", np.float64, (3, _N_CH)),
                  ("st", np.float64, (_N_STATE,)), ("k", np.float64, (_N_COEF,)),
                  ("params", np.float64, (N_PARAMS,)), ("scheme", np.int64),
                  ("head", np.float64, (3,))])
"""One member's washout (record type).

coef, xu: the filter bank of all 10 channels (:class:`~.filters.FilterBank` layout, order 2).
st: ν [rad], previous high-passed Euler rates [rad/s], v_wo [m/s; seed: aircraft body axes,
exact: frame S], previous a_c [m/s², the same axes], tilt (phi, theta) [rad]; advanced in
place. k: k_p,t [1/s], k_p,r [1/s], +-tilt_rate_max [rad/s], the leaky-trapezoid coefficients
of ν [-, s]. params: the parameters in force (:data:`config.PARAM_NAMES` order, SI). scheme:
the translational scheme (index into :data:`SCHEMES`). head: the pilot's head relative to the
moving-frame origin [m, cab body axes] (the exact scheme's cue point). scheme and head are
constants: a reset keeps them.
"""

_WASHOUTS = records(WASHOUT)


@kernel()
def body_to_s_cs(cf: float, sf: float, ct: float, st: float, cp: float, sp: float, vx: float,
                 vy: float, vz: float) -> tuple[float, float, float]:  # pragma: no cover
    """``flip_z(T(euler) v)``: body axes -> fixed frame (z down) -> frame S (z up), one member,
    from the cosines and sines of phi, theta, psi.

    T = Rz(psi) Ry(theta) Rx(phi) of docs/physics.md §2 / :func:`frames.rotation_matrix`, applied as
    three plane rotations (cheaper than forming T). Returns (x, y, z) in S.
    """
    y1 = cf * vy - sf * vz                       # roll about x
    z1 = sf * vy + cf * vz
    x2 = ct * vx + st * z1                       # pitch about y
    z_s = st * vx - ct * z1                      # -(z of the fixed frame): S is z up
    return cp * x2 - sp * y1, sp * x2 + cp * y1, z_s   # yaw about z


@kernel()
def washout_step_1(wo: Record, g: float, dt: float, f0: float, f1: float, f2: float,
                   w0: float, w1: float, w2: float, pose: Array, trig: Array, out: Array,
                   col: int) -> None:  # pragma: no cover - compiled
    """One washout step of one member (:meth:`FSAAWashout.step`, module docstring).

    ``wo``: its :data:`WASHOUT` record, advanced in place; ``g`` [m/s²], ``dt`` [s]. ``f``
    [m/s², aircraft body axes, gravity included], ``w`` [rad/s]: the aircraft cues; ``pose``
    ``(6,)`` the measured cab pose [m, rad; S frame] and ``trig`` ``(6,)`` the cosines and sines
    of its angles (cos phi, sin phi, cos theta, sin theta, cos psi, sin psi). Writes the desired
    velocity (x', y', z' [m/s, S], phi', theta', psi' [rad/s]) into ``out[col:col + 6]``.
    """
    st, k, coef, xu = wo.st, wo.k, wo.coef, wo.xu
    h2 = 0.5 * dt
    inv_dt = 1.0 / dt
    inv_g = 1.0 / g
    phi, theta, psi = pose[3], pose[4], pose[5]
    cf, sf, ct, st_, cp, sp = trig[0], trig[1], trig[2], trig[3], trig[4], trig[5]
    exact = wo.scheme == _EXACT
    if exact:
        # the scaled cue f_s = f_rest + K (f_ac - f_rest), f_rest = (0, 0, -g) the upright
        # 1 g [aircraft body axes], and the acceleration the pilot's head must have to feel
        # it in the cab's attitude, a = T f_s + (0, 0, g) [fixed frame, z down], in frame S
        prm = wo.params
        u0, u1, u2 = body_to_s_cs(cf, sf, ct, st_, cp, sp, prm[_GX] * f0, prm[_GX + 1] * f1,
                                  prm[_GX + 2] * (f2 + g) - g)
        u2 -= g
        u8 = 0.0   # no coordination term: the cab attitude is in T already
        u9 = 0.0
    else:
        u0, u1, u2 = f0, f1, f2 + g                   # gravity out of the heave cue
        # coordination input: the static specific force of the non-tilt attitude ν reached
        # at the end of the last step (one sim step of delay)
        u8 = g * np.sin(st[_S_NU + 1])
        u9 = -g * np.sin(st[_S_NU]) * np.cos(st[_S_NU + 1])
    y0 = filter2_step(coef, xu, 0, u0)
    y1 = filter2_step(coef, xu, 1, u1)
    y2 = filter2_step(coef, xu, 2, u2)
    y3 = filter2_step(coef, xu, 3, w0)
    y4 = filter2_step(coef, xu, 4, w1)
    y5 = filter2_step(coef, xu, 5, w2)
    y6 = filter2_step(coef, xu, 6, f0)
    y7 = filter2_step(coef, xu, 7, f1)
    y8 = filter2_step(coef, xu, 8, u8)
    y9 = filter2_step(coef, xu, 9, u9)
    # Rotational: high-passed Euler rates and the non-tilt attitude ν (leaky trapezoid).
    r0, r1, r2 = euler_rates_cs(cf, sf, ct, np.tan(theta), y3, y4, y5)
    # Washed-out velocity; seed: coordination removes the high-passed specific force of the
    # non-tilt attitude (y8, y9 are zero in the exact scheme).
    v0 = _integrate(st, k, 0, r0, y0 - y8, h2)
    v1 = _integrate(st, k, 1, r1, y1 - y9, h2)
    v2 = _integrate(st, k, 2, r2, y2, h2)
    # Residual tilt, (phi, theta) order: phi from -f_y, theta from +f_x; rate limited.
    tmin, tmax = k[_K_TMIN], k[_K_TMAX]
    dphi = _tilt(st, k, 0, y7 * -inv_g, phi, r0, tmin, tmax, dt, inv_dt)
    dtheta = _tilt(st, k, 1, y6 * inv_g, theta, r1, tmin, tmax, dt, inv_dt)
    dpsi = r2 - k[_K_KPR + 2] * psi
    out[col + 3] = dphi
    out[col + 4] = dtheta
    out[col + 5] = dpsi
    if exact:
        # v is the head's velocity [m/s, S]; the origin's is v - T (omega x head), omega the
        # cab body rate the rotational command asks for
        p, q, r = body_rates_cs(cf, sf, ct, st_, dphi, dtheta, dpsi)
        h = wo.head
        lx, ly, lz = body_to_s_cs(cf, sf, ct, st_, cp, sp, q * h[2] - r * h[1],
                                  r * h[0] - p * h[2], p * h[1] - q * h[0])
        vx, vy, vz = v0 - lx, v1 - ly, v2 - lz
    else:
        # Body axes -> fixed frame (T) -> S (z up)
        vx, vy, vz = body_to_s_cs(cf, sf, ct, st_, cp, sp, v0, v1, v2)
    # Drift compensation.
    out[col] = vx - k[_K_KPT] * pose[0]
    out[col + 1] = vy - k[_K_KPT + 1] * pose[1]
    out[col + 2] = vz - k[_K_KPT + 2] * pose[2]


@kernel()
def _integrate(st: Array, k: Array, i: int, rate: float, a_c: float,
               h2: float) -> float:  # pragma: no cover - compiled
    """Axis ``i`` of :func:`washout_step_1`: ν (leaky trapezoid of the high-passed Euler rate)
    and the washed-out velocity (trapezoid of a_c) [m/s, body axes], which it returns."""
    st[_S_NU + i] = k[_K_NUA + i] * st[_S_NU + i] + k[_K_NUB + i] * (rate + st[_S_RATE + i])
    st[_S_RATE + i] = rate
    v_wo = st[_S_VWO + i] + h2 * (a_c + st[_S_APREV + i])
    st[_S_VWO + i] = v_wo
    st[_S_APREV + i] = a_c
    return v_wo


@kernel()
def _tilt(st: Array, k: Array, i: int, ratio: float, angle: float, rate: float,
          tmin: float, tmax: float, dt: float, inv_dt: float) -> float:  # pragma: no cover
    """Tilt axis ``i`` (0 phi, 1 theta) of :func:`washout_step_1`: the rate-limited tilt
    toward ``asin(ratio)`` and the axis's Euler-rate command [rad/s] it returns (high-passed
    rate + tilt rate - k_p,r (angle - tilt at the start of the step))."""
    target = np.arcsin(min(max(ratio, -1.0), 1.0))
    tilt0 = st[_S_TILT + i]
    tilt_rate = min(max((target - tilt0) * inv_dt, tmin), tmax)
    st[_S_TILT + i] = tilt0 + tilt_rate * dt
    return (rate + tilt_rate) - k[_K_KPR + i] * (angle - tilt0)


@kernel()
def _hp2(c: Array, ch: int, K: float, w: float, z: float,
         h2: float) -> None:  # pragma: no cover - compiled
    """Channel ``ch`` := ``K s² / (s² + 2ζωs + ω²)`` (:func:`filters.high_pass_2`)."""
    two_zw, w2 = 2.0 * z * w, w * w
    discretise_2(c, ch, -two_zw, 1.0, -w2, 0.0, two_zw, w2, -K + 0.0, 0.0, K + 0.0, h2)


@kernel()
def set_params_1(wo: Record, dt: float, p: Array) -> None:  # pragma: no cover - compiled
    """One member takes the parameters ``p`` ``(P,)`` (:data:`config.PARAM_NAMES` order, SI,
    valid): its discrete coefficients (the continuous sections of :mod:`.filters`,
    discretised by :func:`~.filters.discretise_2`) and drift, tilt and ν coefficients; every
    state carries over."""
    c, k = wo.coef, wo.k
    h2 = 0.5 * dt
    # the exact scheme scales the cue before rotating it (washout_step_1): unit-gain filters
    exact = wo.scheme == _EXACT
    for j in range(3):
        _hp2(c, j, 1.0 if exact else p[_GX + j], p[_WX + j], p[_ZX + j], h2)
        K, w = p[_GR + j] + 0.0, p[_WR + j]          # HP1, padded to order 2
        discretise_2(c, 3 + j, -w, 0.0, 0.0, -1.0, w, 0.0, -K, 0.0, K, h2)
        k[_K_KPT + j] = p[_KX + j]
        kpr = p[_KR + j]
        k[_K_KPR + j] = kpr
        k[_K_NUA + j] = (1.0 - h2 * kpr) / (1.0 + h2 * kpr)
        k[_K_NUB + j] = h2 / (1.0 + h2 * kpr)
    kt, wt, zt = p[_GT], p[_WT], p[_ZT]
    for j in range(2):
        discretise_2(c, 6 + j, 0.0, 1.0, -wt * wt, -2.0 * zt * wt + 0.0, 0.0, wt * wt,
                     kt + 0.0, 0.0, 0.0, h2)
        _hp2(c, 8 + j, 1.0, p[_WX + j], p[_ZX + j], h2)
    rmax = p[_RT]
    k[_K_TMAX] = rmax
    k[_K_TMIN] = -rmax
    for i in range(p.shape[0]):
        wo.params[i] = p[i]


@kernel((_WASHOUTS, F8, I1, A2))
def _set_params_batch(wo: np.ndarray, dt: float, members: NDArray[np.intp],
                      p: Array) -> None:  # pragma: no cover - compiled
    for i in range(members.shape[0]):
        set_params_1(wo[members[i]], dt, p[i])


@kernel((_WASHOUTS, F8, F8, A2, A2, A2, A2))
def _step_batch(wo: np.ndarray, g: float, dt: float, f: Array, w: Array, pose: Array,
                out: Array) -> None:  # pragma: no cover - compiled
    trig = np.empty(6)
    for b in range(pose.shape[0]):
        for i in range(3):
            trig[2 * i] = np.cos(pose[b, 3 + i])
            trig[2 * i + 1] = np.sin(pose[b, 3 + i])
        r = wo[b]
        washout_step_1(r, g, dt, f[b, 0], f[b, 1], f[b, 2], w[b, 0], w[b, 1], w[b, 2],
                       pose[b], trig, out[b], 0)
        out[b, 6] = r.st[_S_TILT]
        out[b, 7] = r.st[_S_TILT + 1]
        for i in range(3):
            out[b, 8 + i] = r.st[_S_APREV + i]


class WashoutCommand(NamedTuple):
    """What one washout step produces (all ``(B, ·)`` float64, new arrays).

    velocity: ``(B, 6)`` desired cab velocity: x', y', z' [m/s, simulator frame S, z up] and
        phi', theta', psi' [rad/s, Euler rates], drift compensation included.
    tilt: ``(B, 2)`` residual-tilt angles (phi_tilt, theta_tilt) [rad] reached at the end of
        this step if the tilt rate is followed.
    accel_hp: ``(B, 3)`` the high-passed, coordinated translational cue a_c [m/s², aircraft
        body axes, z down], for diagnostics.
    """

    velocity: Array
    tilt: Array
    accel_hp: Array


class FSAAWashout:
    """The FSAA classical washout for ``batch`` members at sim step ``dt`` [s] (module doc).

    Args:
        batch: number of independent members B.
        dt: sim step [s].
        g: gravity [m/s²].
        params: ``(P,)`` or ``(B, P)`` washout parameters in :data:`config.PARAM_NAMES` order
            (SI: gains [-], omega [rad/s], zeta [-], kp [1/s], tilt_rate_max [rad/s]);
            default: the reference SPMS set, :func:`config.load_washout`.

        state: an array of ``batch`` :data:`WASHOUT` records to work in (a field of a larger
            record, e.g. the core's); default: its own.
        scheme: the translational scheme, one of :data:`SCHEMES` (default ``exact``).
        head: the pilot's head relative to the moving-frame origin [m, cab body axes, z down]
            (the exact scheme's cue point).

    Attributes:
        state: the ``(B,)`` :data:`WASHOUT` records the compiled step takes.
    """

    def __init__(self, batch: int, dt: float, g: float = G0,
                 params: ArrayLike | None = None, state: np.ndarray | None = None,
                 scheme: str = "exact",
                 head: ArrayLike = (0.0, 0.0, -1.0)) -> None:
        if batch < 1:
            raise ValueError(f"batch must be >= 1, got {batch}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        if not (np.isfinite(g) and g > 0):
            raise ValueError(f"g must be a positive number of m/s², got {g!r}")
        self.batch, self.dt, self.g = int(batch), float(dt), float(g)
        self.state = np.zeros(self.batch, dtype=WASHOUT) if state is None else state
        if self.state.shape != (self.batch,) or self.state.dtype != WASHOUT:
            raise ValueError(f"state must be ({self.batch},) records of WASHOUT")
        self.state[:] = np.zeros((), dtype=WASHOUT)
        self.state["k"][:, _K_NUA:_K_NUA + 3] = 1.0
        self.state["params"] = np.nan
        if scheme not in SCHEMES:
            raise ValueError(f"unknown translational scheme {scheme!r}; allowed: "
                             f"{list(SCHEMES)}")
        self.scheme = scheme
        self.state["scheme"] = SCHEMES.index(scheme)
        hd = np.asarray(head, dtype=np.float64)
        if hd.shape != (3,) or not np.isfinite(hd).all():
            raise ValueError(f"head must be 3 finite numbers [m, cab body axes], got {head!r}")
        self.state["head"] = hd
        if params is None:
            from washout_gym.envs.config import load_washout
            params = load_washout().vector()
        self.set_params(params)

    @property
    def params(self) -> Array:
        """A copy of the current ``(B, P)`` parameters."""
        return self.state["params"].copy()

    @property
    def tilt(self) -> Array:
        """``(B, 2)`` a copy of the residual-tilt angles (phi_tilt, theta_tilt) [rad]."""
        return self.state["st"][:, _S_TILT:_S_TILT + 2].copy()

    def set_params(self, params: ArrayLike, idx: IndexLike = None) -> None:
        """Set the washout parameters of members ``idx`` (None = all); every state carries over.

        ``params``: ``(P,)`` (same for all selected) or ``(len(idx), P)``, PARAM_NAMES order,
        SI. Recomputes the discrete coefficients only for members whose values changed.
        """
        members = member_indices(idx, self.batch)
        nb = members.shape[0]
        p = np.asarray(params, dtype=np.float64)
        if p.shape not in ((N_PARAMS,), (nb, N_PARAMS)):
            raise ValueError(f"params must have shape ({N_PARAMS},) or ({nb}, {N_PARAMS}), "
                             f"got {p.shape}")
        p = np.broadcast_to(p, (nb, N_PARAMS))
        changed = ~(p == self.state["params"][members]).all(axis=1)
        if not changed.any():
            return
        self._validate(p)
        _set_params_batch(self.state, self.dt, members[changed],
                          np.ascontiguousarray(p[changed]))

    @staticmethod
    def _validate(p: Array) -> None:
        if (np.isfinite(p).all() and (p[:, _POSITIVE] > 0).all()
                and (p[:, _NONNEG] >= 0).all()):
            return
        if not np.all(np.isfinite(p)):
            bad = sorted({PARAM_NAMES[j] for j in np.argwhere(~np.isfinite(p))[:, 1]})
            raise ValueError(f"washout parameters must be finite; not finite: {bad}")
        for cols, what, ok in ((_POSITIVE, "> 0", p[:, _POSITIVE] > 0),
                               (_NONNEG, ">= 0", p[:, _NONNEG] >= 0)):
            if not np.all(ok):
                bad = sorted({PARAM_NAMES[cols[j]] for j in np.argwhere(~ok)[:, 1]})
                raise ValueError(f"washout parameters {bad} must be {what}")

    def reset(self, idx: IndexLike = None) -> None:
        """Zero every state of members ``idx`` (None = all; int array or bool mask).

        The zero state is the rest state: aircraft at rest and level, cab at neutral.
        """
        sel = batch_index(idx, self.batch)
        self.state["xu"][sel] = 0.0
        self.state["st"][sel] = 0.0

    def step(self, f_ac: ArrayLike, omega_ac: ArrayLike, pose: ArrayLike) -> WashoutCommand:
        """One sim step (module docstring).

        Args:
            f_ac: ``(B, 3)`` aircraft specific force [m/s², aircraft body axes, z down,
                gravity included].
            omega_ac: ``(B, 3)`` aircraft body rates p, q, r [rad/s].
            pose: ``(B, 6)`` measured cab pose: x_s, y_s, z_s [m, frame S, z up], phi, theta,
                psi [rad].
        """
        B = self.batch
        f = np.asarray(f_ac, dtype=np.float64)
        w = np.asarray(omega_ac, dtype=np.float64)
        pz = np.asarray(pose, dtype=np.float64)
        if f.shape != (B, 3) or w.shape != (B, 3) or pz.shape != (B, 6):
            raise ValueError(f"need f_ac ({B}, 3), omega_ac ({B}, 3), pose ({B}, 6); got "
                             f"{f.shape}, {w.shape}, {pz.shape}")
        out = np.empty((B, 11))
        _step_batch(self.state, self.g, self.dt, c64(f), c64(w), c64(pz), out)
        return WashoutCommand(out[:, :6], out[:, 6:8], out[:, 8:11])
