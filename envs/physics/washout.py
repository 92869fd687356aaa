"""The FSAA classical washout, batched (seed section 3 and Figure 5; SPEC sections 2-4).

Input, per batch member and sim step: the aircraft's specific force ``f_ac`` [m/s², aircraft
body axes, z down, gravity included: (0, 0, -g) at rest and level] and angular rate
``omega_ac`` = (p, q, r) [rad/s, body axes] at the pilot station, and the current cab pose
(x_s, y_s, z_s [m, simulator frame S: x fwd, y right, z UP], phi, theta, psi [rad]).
Output: the desired cab velocity commands (x', y', z' [m/s, frame S]; phi', theta', psi'
[rad/s, Euler rates]) that go to the motion-base limiter (SPEC section 5).

The chain, one step (Figure 5; every choice the SPEC leaves open is marked *choice*):

1. Translational high-pass (SPEC 4): ``u = f_ac`` with gravity removed from z,
   ``u_z = f_z + g`` (the z cue is the acceleration, not the 1 g the pilot always feels);
   ``a_hp,j = K_j s² / (s² + 2ζ_j ω_j s + ω_j²) u_j`` for j = x, y, z.
2. Rotational high-pass: ``ω_hp = K_r s / (s + ω_r) ω_ac`` per body axis (first order, the
   SPEC's default), then body rates -> Euler rates of the cab with the *measured cab
   attitude* (:func:`frames.body_rates_to_euler_rates`; seed: "gimbal angle transformation
   from aircraft body axes to simulator cab axes").
3. Coordination (seed section 3: "the forward and side forces resulting from washed out high
   frequency rotational rates are subtracted from the high frequency translational cues"):
   the high-frequency (non-tilt) cab attitude ``ν = (φ_hp, θ_hp, ψ_hp)`` is kept as a state,
   and the static specific force it creates, ``c_x = g sin θ_hp``,
   ``c_y = −g sin φ_hp cos θ_hp`` (a cab at rest with pitch θ feels ``f_x = +g sin θ`` and
   with roll φ feels ``f_y = −g sin φ cos θ``; SPEC 2, f = a − g), is subtracted from the
   translational cue *through the same surge/sway high-pass* (unit gain, ω_j, ζ_j):
   ``a_c,j = a_hp,j − HP2_j(c_j)``. *choice*: subtracting ``c_j`` after the high-pass, as a
   literal reading of "subtracted from the high frequency cue" allows, leaves its low
   frequencies in the integrators, and double integration walks the cab to its stops
   (measured: a 3 deg/s roll-rate sinusoid alone drove sway to 1.8 m on the FSAA); through
   the high-pass it is washed out like any translational cue. ``ν`` enters with one sim step
   of delay (the bank runs all channels at once). No heave coordination, none for yaw
   (seed section 3).
   *choice*: ``ν`` integrates the high-passed Euler rates *with the same leak k_p,r that the
   angular drift compensation applies to the cab*, ``ν' = ω_hp,Euler − k_p,r ν``, so that
   ``ν`` is the non-tilt attitude the cab is actually commanded to (SPEC: "the non-tilt part
   of the cab attitude"). A pure integral would not return to zero after a sustained rate
   (a first-order high-pass on rate leaves a constant angle K r/ω_r) while the cab does, and
   the coordination term would then push a constant false acceleration into the surge/sway
   integrators for ever. *choice*: the exact static ``sin`` form rather than ``g θ``; the two
   agree to 0.1 % below 3 deg.
4. Washed-out velocity (SPEC 4): ``v_wo = ∫ a_c dt`` [m/s, aircraft body axes], then to frame
   S: ``v_S = flip_z(T(cab attitude) v_wo)`` (SPEC 2: T takes body components to the z-down
   fixed frame; S is z up).
5. Translational drift compensation (SPEC 4, position feedback):
   ``v_cmd,j = v_S,j − k_p,j x_s,j`` with the measured cab position [m, frame S].
   *Note*: the seed applies this after limiting ("the outgoing velocity is then
   compensated"); here it is part of the washout command, as SPEC 4 writes it. A limiter that
   wants the seed's order can add ``k_p x_s`` back before limiting.
6. Residual tilt (SPEC 4, surge↔pitch and sway↔roll only): ``f_lp = K_t ω_t² / (s² + 2ζ_t
   ω_t s + ω_t²) f_ac`` on the x and y components as given (at rest they are zero; gravity is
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
tilt rate limiter is an exact discrete rule. The step is one compiled (numba) kernel,
:func:`washout_step`, looping over the batch inside compiled code; the fused sim step of
:mod:`.kernels` calls the same kernel. Parameters (:data:`config.PARAM_NAMES`
order) may change between any two steps; every state carries over. At rest and level with the cab at
neutral (f = (0, 0, −g), ω = 0), every command is exactly zero.

Sources: seed (NASA-Ames, 1977) section 3 and Figure 5; SPEC sections 2-4; classical washout
as in Reid & Nahon (1985, UTIAS Report 296).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from washout_gym.envs.config import PARAM_INDEX, PARAM_NAMES
from washout_gym.envs.physics.filters import (
    IndexLike,
    TustinFilter,
    batch_index,
    concat_channels,
    high_pass_1,
    high_pass_2,
    low_pass_2,
    pad_order,
    tustin_step,
)
from washout_gym.envs.physics.frames import euler_rates_cs
from washout_gym.envs.physics.jit import A2, A3, F8, c64
from washout_gym.envs.units import G0

Array = NDArray[np.float64]

__all__ = ["FSAAWashout", "WashoutCommand", "N_PARAMS", "washout_step"]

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

# Channels of the one filter bank: translational HP2, rotational HP1 (padded), tilt LP2, and
# the coordination term through the surge/sway HP2 (unit gain).
_CH_T, _CH_R, _CH_L, _CH_C = slice(0, 3), slice(3, 6), slice(6, 8), slice(8, 10)
_N_CH = 10


# Columns of the packed per-member state (B, 14) and coefficients (B, 14) of the kernel.
_S_NU, _S_RATE, _S_VWO, _S_APREV, _S_TILT, _N_STATE = 0, 3, 6, 9, 12, 14
_K_KPT, _K_KPR, _K_TMAX, _K_TMIN, _K_NUA, _K_NUB, _N_COEF = 0, 3, 6, 7, 8, 11, 14


@numba.njit(cache=True)
def body_to_s_1(phi: float, theta: float, psi: float, vx: float, vy: float,
                vz: float) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """``flip_z(T(euler) v)``: body axes -> fixed frame (z down) -> frame S (z up), one member.

    T = Rz(psi) Ry(theta) Rx(phi) of SPEC section 2 / :func:`frames.rotation_matrix`, applied as
    three plane rotations (cheaper than forming T). Angles [rad]; returns (x, y, z) in S.
    """
    return body_to_s_cs(np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi),
                        np.sin(psi), vx, vy, vz)


@numba.njit(cache=True)
def body_to_s_cs(cf: float, sf: float, ct: float, st: float, cp: float, sp: float, vx: float,
                 vy: float, vz: float) -> tuple[float, float, float]:  # pragma: no cover
    """:func:`body_to_s_1` from the cosines and sines of the angles (shared with a caller)."""
    y1 = cf * vy - sf * vz                       # roll about x
    z1 = sf * vy + cf * vz
    x2 = ct * vx + st * z1                       # pitch about y
    z_s = st * vx - ct * z1                      # -(z of the fixed frame): S is z up
    return cp * x2 - sp * y1, sp * x2 + cp * y1, z_s   # yaw about z


@numba.njit((A2, A2, A2), cache=True)
def _body_to_s_batch(euler: Array, v: Array, out: Array) -> None:  # pragma: no cover
    for b in range(v.shape[0]):
        out[b, 0], out[b, 1], out[b, 2] = body_to_s_1(euler[b, 0], euler[b, 1], euler[b, 2],
                                                      v[b, 0], v[b, 1], v[b, 2])


def _body_to_s(euler: Array, v: Array, out: Array) -> None:
    """``out[:, 0:3] = flip_z(T(euler) v)`` (:func:`body_to_s_1` per member); ``euler``
    ``(B, 3)`` [rad], ``v`` ``(B, 3)``, ``out`` ``(B, >= 3)`` written in place."""
    _body_to_s_batch(c64(euler), c64(v), out)


@numba.njit((A3, A3, A2, A2, F8, F8, A2, A2, A2), cache=True)
def washout_step(coef: Array, xu: Array, st: Array, k: Array, g: float, dt: float,
                 f: Array, w: Array, pose: Array
                 ) -> tuple[Array, Array, Array]:  # pragma: no cover - compiled
    """One washout step for the whole batch (:meth:`FSAAWashout.step`, module docstring).

    ``coef``, ``xu``: the filter bank's coefficients and state (:func:`filters.tustin_step`);
    ``st`` ``(B, 14)``: ν [rad], previous high-passed Euler rates [rad/s], v_wo [m/s, body
    axes], previous a_c [m/s², body axes], tilt (phi, theta) [rad], advanced in place; ``k``
    ``(B, 14)``: k_p,t [1/s], k_p,r [1/s], +-tilt_rate_max [rad/s], leaky-trapezoid
    coefficients of ν; ``g`` [m/s²], ``dt`` [s]; ``f``, ``w``, ``pose`` as for the method.

    Returns new arrays ``(velocity (B, 6), tilt (B, 2), accel_hp (B, 3))``.
    """
    nb = f.shape[0]
    h2 = 0.5 * dt
    inv_dt = 1.0 / dt
    inv_g = 1.0 / g
    u = np.empty((nb, 10))
    for b in range(nb):
        u[b, 0] = f[b, 0]
        u[b, 1] = f[b, 1]
        u[b, 2] = f[b, 2] + g                    # gravity out of the heave cue
        u[b, 3] = w[b, 0]
        u[b, 4] = w[b, 1]
        u[b, 5] = w[b, 2]
        u[b, 6] = f[b, 0]
        u[b, 7] = f[b, 1]
        # coordination input: the static specific force of the non-tilt attitude ν reached
        # at the end of the last step (one sim step of delay)
        u[b, 8] = g * np.sin(st[b, _S_NU + 1])
        u[b, 9] = -g * np.sin(st[b, _S_NU]) * np.cos(st[b, _S_NU + 1])
    y = tustin_step(coef, xu, u)
    vel = np.empty((nb, 6))
    tilt = np.empty((nb, 2))
    acc = np.empty((nb, 3))
    rate = np.empty(3)
    a_c = np.empty(3)
    v_wo = np.empty(3)
    for b in range(nb):
        phi, theta, psi = pose[b, 3], pose[b, 4], pose[b, 5]
        cf, sf, ct, st_ = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
        # Rotational: high-passed Euler rates and the non-tilt attitude ν (leaky trapezoid).
        rate[0], rate[1], rate[2] = euler_rates_cs(cf, sf, ct, np.tan(theta), y[b, 3], y[b, 4],
                                                   y[b, 5])
        # Coordination: remove the high-passed specific force of the non-tilt attitude.
        a_c[0] = y[b, 0] - y[b, 8]
        a_c[1] = y[b, 1] - y[b, 9]
        a_c[2] = y[b, 2]
        for i in range(3):
            st[b, _S_NU + i] = (k[b, _K_NUA + i] * st[b, _S_NU + i]
                                + k[b, _K_NUB + i] * (rate[i] + st[b, _S_RATE + i]))
            st[b, _S_RATE + i] = rate[i]
            # Washed-out velocity (trapezoid) [m/s, body axes].
            v_wo[i] = st[b, _S_VWO + i] + h2 * (a_c[i] + st[b, _S_APREV + i])
            st[b, _S_VWO + i] = v_wo[i]
            st[b, _S_APREV + i] = a_c[i]
            acc[b, i] = a_c[i]
        # Body axes -> fixed frame (T) -> S (z up); drift compensation.
        vx, vy, vz = body_to_s_cs(cf, sf, ct, st_, np.cos(psi), np.sin(psi), v_wo[0], v_wo[1],
                                  v_wo[2])
        vel[b, 0] = vx - k[b, _K_KPT] * pose[b, 0]
        vel[b, 1] = vy - k[b, _K_KPT + 1] * pose[b, 1]
        vel[b, 2] = vz - k[b, _K_KPT + 2] * pose[b, 2]
        # Residual tilt, (phi, theta) order: phi from -f_y, theta from +f_x; rate limited.
        tmin, tmax = k[b, _K_TMIN], k[b, _K_TMAX]
        err = (phi, theta, psi)
        for i in range(2):
            ratio = y[b, 7 - i] * (-inv_g if i == 0 else inv_g)
            target = np.arcsin(min(max(ratio, -1.0), 1.0))
            tilt0 = st[b, _S_TILT + i]
            tilt_rate = min(max((target - tilt0) * inv_dt, tmin), tmax)
            tilt[b, i] = tilt0 + tilt_rate * dt
            st[b, _S_TILT + i] = tilt[b, i]
            # Rotational commands: high-passed rates + tilt rate - k_p (non-tilt attitude).
            vel[b, 3 + i] = (rate[i] + tilt_rate) - k[b, _K_KPR + i] * (err[i] - tilt0)
        vel[b, 5] = rate[2] - k[b, _K_KPR + 2] * psi
    return vel, tilt, acc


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
    """

    def __init__(self, batch: int, dt: float, g: float = G0,
                 params: ArrayLike | None = None) -> None:
        if batch < 1:
            raise ValueError(f"batch must be >= 1, got {batch}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        if not (np.isfinite(g) and g > 0):
            raise ValueError(f"g must be a positive number of m/s², got {g!r}")
        self.batch, self.dt, self.g = int(batch), float(dt), float(g)
        B = self.batch
        self._bank = TustinFilter(B, _N_CH, 2, self.dt)
        self._params = np.full((B, N_PARAMS), np.nan)
        # Coefficients and state beyond the filter bank, packed for the kernel (views below).
        self._k = np.zeros((B, _N_COEF))
        self._st = np.zeros((B, _N_STATE))
        self._bind_views()
        self._nu_a[:] = 1.0
        if params is None:
            from washout_gym.envs.config import load_washout
            params = load_washout().vector()
        self.set_params(params)

    def _bind_views(self) -> None:
        """The named coefficient and state views of the packed ``_k`` and ``_st``."""
        self._kp_t = self._k[:, _K_KPT:_K_KPT + 3]          # [1/s]
        self._kp_r = self._k[:, _K_KPR:_K_KPR + 3]          # [1/s]
        self._tilt_max = self._k[:, _K_TMAX:_K_TMAX + 1]    # [rad/s]
        self._tilt_min = self._k[:, _K_TMIN:_K_TMIN + 1]    # -tilt_max [rad/s]
        self._nu_a = self._k[:, _K_NUA:_K_NUA + 3]          # leaky-trapezoid coefficients of ν
        self._nu_b = self._k[:, _K_NUB:_K_NUB + 3]          # [-], [s]
        self._nu = self._st[:, _S_NU:_S_NU + 3]             # non-tilt Euler angles ν [rad]
        self._rate_hp_prev = self._st[:, _S_RATE:_S_RATE + 3]   # previous HP Euler rates
        self._v_wo = self._st[:, _S_VWO:_S_VWO + 3]         # washed-out velocity [m/s, body]
        self._a_prev = self._st[:, _S_APREV:_S_APREV + 3]   # previous a_c [m/s², body axes]
        self._tilt = self._st[:, _S_TILT:_S_TILT + 2]       # (phi_tilt, theta_tilt) [rad]

    def __setstate__(self, state: dict) -> None:
        # pickle copies views as separate arrays: bind them to the packed arrays again, or
        # the kernel (which writes the packed arrays) and the views would drift apart
        self.__dict__.update(state)
        self._bind_views()

    @property
    def params(self) -> Array:
        """A copy of the current ``(B, P)`` parameters."""
        return self._params.copy()

    def set_params(self, params: ArrayLike, idx: IndexLike = None) -> None:
        """Set the washout parameters of members ``idx`` (None = all); every state carries over.

        ``params``: ``(P,)`` (same for all selected) or ``(len(idx), P)``, PARAM_NAMES order,
        SI. Recomputes the discrete coefficients only when a value actually changed.
        """
        sel = batch_index(idx, self.batch)
        nb = len(range(self.batch)[sel]) if isinstance(sel, slice) else len(sel)
        p = np.asarray(params, dtype=np.float64)
        if p.shape not in ((N_PARAMS,), (nb, N_PARAMS)):
            raise ValueError(f"params must have shape ({N_PARAMS},) or ({nb}, {N_PARAMS}), "
                             f"got {p.shape}")
        p = np.broadcast_to(p, (nb, N_PARAMS))
        if np.array_equal(p, self._params[sel]):
            return
        self._validate(p)
        kt, wt, zt = (p[:, [i, i]] for i in _I_TILT[:3])
        self._bank.set_continuous(concat_channels(
            high_pass_2(p[:, _I_GAIN_T], p[:, _I_OMEGA_T], p[:, _I_ZETA_T]),
            pad_order(high_pass_1(p[:, _I_GAIN_R], p[:, _I_OMEGA_R]), 2),
            low_pass_2(kt, wt, zt),
            high_pass_2(np.ones((nb, 2)), p[:, _I_OMEGA_T[:2]], p[:, _I_ZETA_T[:2]])), sel)
        rmax = p[:, _I_TILT[3]:_I_TILT[3] + 1]
        self._kp_t[sel] = p[:, _I_KP_T]
        kpr = p[:, _I_KP_R]
        self._kp_r[sel] = kpr
        h2 = 0.5 * self.dt
        self._nu_a[sel] = (1.0 - h2 * kpr) / (1.0 + h2 * kpr)
        self._nu_b[sel] = h2 / (1.0 + h2 * kpr)
        self._tilt_max[sel] = rmax
        self._tilt_min[sel] = -rmax
        self._params[sel] = p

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
        self._bank.reset(sel)
        for a in (self._nu, self._rate_hp_prev, self._v_wo, self._a_prev, self._tilt):
            a[sel] = 0.0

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
        vel, tilt, a_c = washout_step(self._bank._coef, self._bank._xu, self._st, self._k,
                                      self.g, self.dt, c64(f), c64(w), c64(pz))
        return WashoutCommand(vel, tilt, a_c)
