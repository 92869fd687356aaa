"""Dryden turbulence at the pilot station (MIL-HDBK-1797, section on atmospheric disturbances;
the same forms as MIL-F-8785C, section 3.7).

Gust velocities (u_g, v_g, w_g) [m/s, body axes] and rotational gust components
(p_g, q_g, r_g) [rad/s] have the one-sided spectra (omega [rad/s], V airspeed [m/s]; lengths in
the MIL-F-8785C convention, L_v,w = 2 L_v,w of MIL-HDBK-1797's own notation):

    Phi_u(w) = sigma_u² (2 L_u / (pi V)) / (1 + (L_u w / V)²)
    Phi_v(w) = sigma_v² (L_v / (pi V)) (1 + 3 (L_v w / V)²) / (1 + (L_v w / V)²)²   (w: same)
    Phi_p(w) = sigma_w² / (V L_w) * 0.8 (pi L_w / (4 b))^(1/3) / (1 + (4 b w / (pi V))²)
    Phi_q(w) = (w / V)² / (1 + (4 b w / (pi V))²) Phi_w(w)       q_g = +dw_g/dx
    Phi_r(w) = (w / V)² / (1 + (3 b w / (pi V))²) Phi_v(w)       r_g = -dv_g/dx

with each integral over 0 < w < inf equal to the variance. Low-altitude scales (h < 1000 ft,
h in ft): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W20 (W20 the wind
speed at 20 ft), sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4.

The shaping filters are realised as one linear state-space system driven by four independent
white noises (u, v, w, p) and sampled EXACTLY (Van Loan's discretisation of the noise
covariance), so the sampled sequence has the continuous spectrum up to aliasing.

Aircraft response, a quasi-static gust model (the project's choice, stated here): the specific
force deviation is K * gust velocity per axis, Delta f = (K_x u_g, K_y v_g, K_z w_g) [m/s², body
axes], with K [1/s] the gust sensitivities from the config (for K_z about rho V S C_L_alpha /
(2 m), the classical gust-load factor: an updraft, w_g < 0, makes f_z more negative); the
body rates are ``rate_gain`` times the rotational gust components.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from washout_gym.envs.config import Reader
from washout_gym.envs.scenarios.record import Array, Scenario
from washout_gym.envs.util.units import FT, G0


@dataclass(frozen=True)
class DrydenParams:
    """One Dryden family: altitude [m], true airspeed [m/s], wingspan [m], gust sensitivities
    [1/s] (x, y, z), rate gain [-], duration [s], and per variant the wind speed at 20 ft
    [m/s] (light / moderate / severe: about 7.7, 15.4, 23.1 m/s = 15, 30, 45 kt)."""

    duration_s: float
    altitude_m: float
    airspeed_m_s: float
    wingspan_m: float
    gust_sensitivity_1_s: tuple[float, float, float]
    rate_gain: float
    w20_m_s: dict[str, float]


def read_params(r: Reader, variants: list[str]) -> DrydenParams:
    """Read a Dryden family's ``params`` (:class:`DrydenParams`, SI) with a wind speed at 20 ft
    for each of ``variants``; every value range-checked, unknown keys rejected."""
    w = r.sub("w20_m_s")
    w20 = {v: w.float(v, 0.0, 40.0, lo_open=True) for v in variants}
    w.finish()
    k = r.vector("gust_sensitivity_1_s", 3, 0.0, 5.0)
    p = DrydenParams(
        duration_s=r.float("duration_s", 1.0, 3600.0),
        altitude_m=r.float("altitude_m", 3.0, 1000.0 * FT),
        airspeed_m_s=r.float("airspeed_m_s", 5.0, 400.0),
        wingspan_m=r.float("wingspan_m", 1.0, 100.0),
        gust_sensitivity_1_s=(k[0], k[1], k[2]),
        rate_gain=r.float("rate_gain", 0.0, 5.0),
        w20_m_s=w20)
    r.finish()
    return p


@dataclass(frozen=True)
class Scales:
    """Dryden scale lengths [m] (MIL-F-8785C convention) and intensities [m/s]."""

    L_u: float
    L_v: float
    L_w: float
    sigma_u: float
    sigma_v: float
    sigma_w: float


def low_altitude_scales(h_m: float, w20_m_s: float) -> Scales:
    """MIL-HDBK-1797 / MIL-F-8785C low-altitude model (h < 1000 ft); formulas in feet."""
    h = h_m / FT
    d = 0.177 + 0.000823 * h
    L_uv = h / d**1.2 * FT
    sigma_w = 0.1 * w20_m_s
    sigma_uv = sigma_w / d**0.4
    return Scales(L_uv, L_uv, h_m, sigma_uv, sigma_uv, sigma_w)


def psd(component: str, omega: Array, s: Scales, V: float, b: float) -> Array:
    """One-sided Dryden PSD of a gust component at angular frequency ``omega`` [rad/s]:
    [(m/s)²/(rad/s)] for u, v, w; [(rad/s)²/(rad/s)] for p, q, r (formulas in the module
    docstring)."""
    w = np.asarray(omega, dtype=np.float64)

    def lateral(sig: float, L: float) -> Array:
        x = (L * w / V) ** 2
        return sig**2 * (L / (math.pi * V)) * (1.0 + 3.0 * x) / (1.0 + x) ** 2

    if component == "u":
        return s.sigma_u**2 * (2.0 * s.L_u / (math.pi * V)) / (1.0 + (s.L_u * w / V) ** 2)
    if component == "v":
        return lateral(s.sigma_v, s.L_v)
    if component == "w":
        return lateral(s.sigma_w, s.L_w)
    if component == "p":
        return (s.sigma_w**2 / (V * s.L_w) * 0.8 * (math.pi * s.L_w / (4.0 * b)) ** (1.0 / 3.0)
                / (1.0 + (4.0 * b * w / (math.pi * V)) ** 2))
    if component == "q":
        return (w / V) ** 2 / (1.0 + (4.0 * b * w / (math.pi * V)) ** 2) * lateral(s.sigma_w,
                                                                                    s.L_w)
    if component == "r":
        return (w / V) ** 2 / (1.0 + (3.0 * b * w / (math.pi * V)) ** 2) * lateral(s.sigma_v,
                                                                                    s.L_v)
    raise ValueError(f"unknown Dryden component {component!r}")


# ---------------------------------------------------------------------------------------------
# Shaping filters
# ---------------------------------------------------------------------------------------------

NOISE_INTENSITY = math.pi
"""Intensity q of each unit white noise: with E[n(t) n(t+tau)] = q delta(tau), a filter H gives
the one-sided output PSD (q / pi) |H(j w)|², so q = pi makes it |H|² exactly."""


def _second_order(sig: float, L: float, V: float) -> tuple[Array, Array, Array]:
    """H(s) = sig sqrt(L/(pi V)) (1 + sqrt(3) tau s) / (1 + tau s)², tau = L / V, as
    (A, B, C) in controllable canonical form."""
    tau = L / V
    K = sig * math.sqrt(L / (math.pi * V))
    A = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
    B = np.array([0.0, 1.0])
    C = np.array([K / tau**2, K * math.sqrt(3.0) * tau / tau**2])
    return A, B, C


def gust_system(s: Scales, V: float, b: float) -> tuple[Array, Array, Array]:
    """Continuous (A, B, C) with noises (n_u, n_v, n_w, n_p) and outputs
    (u_g, v_g, w_g, p_g, q_g, r_g). States: u(1), v(2), w(2), p(1), q(1), r(1)."""
    A = np.zeros((8, 8))
    B = np.zeros((8, 4))
    C = np.zeros((6, 8))
    # u: first order, K / (1 + tau s)
    tau_u = s.L_u / V
    A[0, 0] = -1.0 / tau_u
    B[0, 0] = s.sigma_u * math.sqrt(2.0 * s.L_u / (math.pi * V)) / tau_u
    C[0, 0] = 1.0
    # v (states 1-2) and w (states 3-4)
    for (i0, noise, out, sig, L) in ((1, 1, 1, s.sigma_v, s.L_v), (3, 2, 2, s.sigma_w, s.L_w)):
        a2, b2, c2 = _second_order(sig, L, V)
        A[i0:i0 + 2, i0:i0 + 2] = a2
        B[i0:i0 + 2, noise] = b2
        C[out, i0:i0 + 2] = c2
    # p (state 5): first order in 4b/(pi V)
    tau_p = 4.0 * b / (math.pi * V)
    k_p = math.sqrt(0.8 / (V * s.L_w) * (math.pi * s.L_w / (4.0 * b)) ** (1.0 / 3.0))
    A[5, 5] = -1.0 / tau_p
    B[5, 3] = s.sigma_w * k_p / tau_p
    C[3, 5] = 1.0
    # q (state 6) = (s / V) / (1 + tau_q s) w_g ; r (state 7) = -(s / V) / (1 + tau_r s) v_g
    for (iq, out, src, tau, sign) in ((6, 4, 2, 4.0 * b / (math.pi * V), 1.0),
                                     (7, 5, 1, 3.0 * b / (math.pi * V), -1.0)):
        # d(gust)/dt = C_src A x + C_src B n  (no feedthrough: the gust filters are proper)
        dx = C[src] @ A
        dn = C[src] @ B
        A[iq, :] += sign * dx / (V * tau)
        A[iq, iq] += -1.0 / tau
        B[iq, :] += sign * dn / (V * tau)
        C[out, iq] = 1.0
    return A, B, C


def expm(M: Array) -> Array:
    """Matrix exponential by scaling and squaring with a Taylor series (small matrices)."""
    norm = float(np.max(np.sum(np.abs(M), axis=1)))
    j = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    X = M / 2.0**j
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for k in range(1, 30):
        term = term @ X / k
        E = E + term
        if float(np.max(np.abs(term))) < 1e-18:
            break
    for _ in range(j):
        E = E @ E
    return E


def discretise(A: Array, B: Array, q: float, dt: float) -> tuple[Array, Array]:
    """Exact sampled form x[k+1] = Ad x[k] + w[k], w ~ N(0, Qd), of x' = A x + B n with white
    noise of intensity q (Van Loan 1978). Returns (Ad, a square root G of Qd: Qd = G G^T)."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = q * B @ B.T
    M[n:, n:] = A.T
    E = expm(M * dt)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    Qd = 0.5 * (Qd + Qd.T)
    lam, vec = np.linalg.eigh(Qd)
    G = vec * np.sqrt(np.clip(lam, 0.0, None))
    return Ad, G


def stationary_covariance(Ad: Array, G: Array, iters: int = 60) -> Array:
    """P = Ad P Ad^T + G G^T by doubling (starts the filter in its stationary state)."""
    P = G @ G.T
    Ak = Ad.copy()
    for _ in range(iters):
        P = P + Ak @ P @ Ak.T
        Ak = Ak @ Ak
        if float(np.max(np.abs(Ak))) < 1e-300:
            break
    return P


def gusts(rng: np.random.Generator, s: Scales, V: float, b: float, dt: float,
          n: int) -> Array:
    """``(n, 6)`` sampled (u_g, v_g, w_g [m/s], p_g, q_g, r_g [rad/s]), stationary from the
    first sample."""
    A, B, C = gust_system(s, V, b)
    Ad, G = discretise(A, B, NOISE_INTENSITY, dt)
    P = stationary_covariance(Ad, G)
    lam, vec = np.linalg.eigh(0.5 * (P + P.T))
    x = (vec * np.sqrt(np.clip(lam, 0.0, None))) @ rng.standard_normal(A.shape[0])
    noise = rng.standard_normal((n, A.shape[0])) @ G.T
    out = np.empty((n, 6))
    for k in range(n):
        out[k] = C @ x
        x = Ad @ x + noise[k]
    return out


def dryden(name: str, family: str, variant: str, rng: np.random.Generator, p: DrydenParams,
           dt: float) -> Scenario:
    """A Dryden turbulence scenario (see the module docstring for the model)."""
    n = int(round(p.duration_s / dt)) + 1
    t = np.arange(n, dtype=np.float64) * dt
    s = low_altitude_scales(p.altitude_m, p.w20_m_s[variant])
    g = gusts(rng, s, p.airspeed_m_s, p.wingspan_m, dt, n)
    f = np.zeros((n, 3))
    f[:, 2] = -G0
    f += g[:, :3] * np.array(p.gust_sensitivity_1_s)
    w = p.rate_gain * g[:, 3:]
    params: dict[str, Any] = {
        "intensity": variant, "w20_m_s": p.w20_m_s[variant], "altitude_m": p.altitude_m,
        "airspeed_m_s": p.airspeed_m_s, "wingspan_m": p.wingspan_m,
        "gust_sensitivity_1_s": list(p.gust_sensitivity_1_s), "rate_gain": p.rate_gain,
        "scales": {"L_u_m": s.L_u, "L_v_m": s.L_v, "L_w_m": s.L_w, "sigma_u_m_s": s.sigma_u,
                   "sigma_v_m_s": s.sigma_v, "sigma_w_m_s": s.sigma_w},
    }
    return Scenario(name, family, "synthetic", t, f, w, np.gradient(w, t, axis=0), None, params)
