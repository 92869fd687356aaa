"""Frames and rotations (docs/physics.md §2; seed eqs. 4-8 and the reconstructed eq. 16).

Conventions:
- Body axes (aircraft and cab): x forward, y right, z down.
- Fixed (base) frame of the hexapod: origin at the centroid of the lower attach points,
  x forward, y right, z down.
- Simulator position frame S (seed): x forward, y right, z UP (left-handed).
- Euler angles (phi, theta, psi) [rad], yaw-pitch-roll order.

Every public function is batched: arrays carry a leading batch axis ``(B, ...)``. Each one is a
thin wrapper over a per-member compiled (numba) helper that the compiled sim step of the
washout, the motion base and the cab cues calls directly: one implementation of each formula.
The helpers take scalars (or cosines and sines the caller has already computed, ``*_cs``) and
write into a member's arrays (fields of its record, :data:`~.motion_base.BASE`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.physics.jit import A2, A3, F8, c64, kernel
from washout_gym.envs.util.units import G0

Array = NDArray[np.float64]

@kernel()
def rotation_cs(cf: float, sf: float, ct: float, st: float, cp: float, sp: float,
                T: Array) -> None:  # pragma: no cover - compiled
    """Write T of seed eq. 8 (body -> fixed) into ``T`` ``(3, 3)``, from the cosines and sines
    of phi, theta, psi."""
    T[0, 0] = ct * cp
    T[0, 1] = sf * st * cp - cf * sp
    T[0, 2] = cf * st * cp + sf * sp
    T[1, 0] = ct * sp
    T[1, 1] = sf * st * sp + cf * cp
    T[1, 2] = cf * st * sp - sf * cp
    T[2, 0] = -st
    T[2, 1] = sf * ct
    T[2, 2] = cf * ct


@kernel()
def rotation_1(phi: float, theta: float, psi: float, T: Array,
               b: int) -> None:  # pragma: no cover - compiled
    """:func:`rotation_cs` from the angles [rad], into ``T[b]`` of a ``(B, 3, 3)`` array."""
    rotation_cs(np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi),
                np.sin(psi), T[b])


@kernel()
def euler_rates_1(phi: float, theta: float, p: float, q: float, r: float
                  ) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """One member's body rates (p, q, r) -> Euler rates [rad/s].

    :func:`body_rates_to_euler_rates`; angles [rad].
    """
    return euler_rates_cs(np.cos(phi), np.sin(phi), np.cos(theta), np.tan(theta), p, q, r)


@kernel()
def euler_rates_cs(cf: float, sf: float, ct: float, tt: float, p: float, q: float, r: float
                   ) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """:func:`euler_rates_1` from cos/sin of phi, cos/tan of theta (shared with a caller)."""
    qs_rc = q * sf + r * cf
    return p + qs_rc * tt, q * cf - r * sf, qs_rc / ct


@kernel()
def body_rates_1(phi: float, theta: float, dphi: float, dtheta: float, dpsi: float
                 ) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """One member's Euler rates -> body rates (p, q, r) [rad/s].

    :func:`euler_rates_to_body_rates`; angles [rad].
    """
    return body_rates_cs(np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), dphi, dtheta,
                         dpsi)


@kernel()
def body_rates_cs(cf: float, sf: float, ct: float, st: float, dphi: float, dtheta: float,
                  dpsi: float) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """:func:`body_rates_1` from cos/sin of phi and theta (shared with a caller)."""
    return dphi - dpsi * st, dtheta * cf + dpsi * sf * ct, -dtheta * sf + dpsi * cf * ct


@kernel()
def specific_force_1(T: Array, a0: float, a1: float, a2: float, w0: float, w1: float,
                     w2: float, al0: float, al1: float, al2: float, r: Array,
                     g: float) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """One member of :func:`specific_force_at_point`: ``T`` ``(3, 3)`` body -> fixed; ``a``
    the fixed-frame acceleration [m/s², z down]; ``w``, ``al`` body rate [rad/s] and angular
    acceleration [rad/s²]; ``r`` ``(3,)`` the point [m, body axes]. Returns f [m/s², body
    axes]."""
    a2 = a2 - g
    # omega x r, then alpha x r + omega x (omega x r)
    wr0 = w1 * r[2] - w2 * r[1]
    wr1 = w2 * r[0] - w0 * r[2]
    wr2 = w0 * r[1] - w1 * r[0]
    c0 = (al1 * r[2] - al2 * r[1]) + (w1 * wr2 - w2 * wr1)
    c1 = (al2 * r[0] - al0 * r[2]) + (w2 * wr0 - w0 * wr2)
    c2 = (al0 * r[1] - al1 * r[0]) + (w0 * wr1 - w1 * wr0)
    return ((a0 * T[0, 0] + a1 * T[1, 0] + a2 * T[2, 0]) + c0,
            (a0 * T[0, 1] + a1 * T[1, 1] + a2 * T[2, 1]) + c1,
            (a0 * T[0, 2] + a1 * T[1, 2] + a2 * T[2, 2]) + c2)


@kernel((A2,))
def _rotation_batch(euler: Array) -> Array:  # pragma: no cover - compiled
    n = euler.shape[0]
    T = np.empty((n, 3, 3))
    for b in range(n):
        rotation_1(euler[b, 0], euler[b, 1], euler[b, 2], T, b)
    return T


@kernel((A2, A2))
def _euler_rates_batch(euler: Array, pqr: Array) -> Array:  # pragma: no cover - compiled
    out = np.empty(pqr.shape)
    for b in range(pqr.shape[0]):
        out[b, 0], out[b, 1], out[b, 2] = euler_rates_1(euler[b, 0], euler[b, 1], pqr[b, 0],
                                                        pqr[b, 1], pqr[b, 2])
    return out


@kernel((A2, A2))
def _body_rates_batch(euler: Array, rates: Array) -> Array:  # pragma: no cover - compiled
    out = np.empty(rates.shape)
    for b in range(rates.shape[0]):
        out[b, 0], out[b, 1], out[b, 2] = body_rates_1(euler[b, 0], euler[b, 1], rates[b, 0],
                                                       rates[b, 1], rates[b, 2])
    return out


@kernel((A3, A2, A2, A2, A2, F8))
def _specific_force_batch(T: Array, a: Array, w: Array, al: Array, r: Array,
                          g: float) -> Array:  # pragma: no cover - compiled
    out = np.empty((a.shape[0], 3))
    for b in range(a.shape[0]):
        out[b, 0], out[b, 1], out[b, 2] = specific_force_1(
            T[b], a[b, 0], a[b, 1], a[b, 2], w[b, 0], w[b, 1], w[b, 2], al[b, 0], al[b, 1],
            al[b, 2], r[b], g)
    return out


def rotation_matrix(euler: Array) -> Array:
    """Euler angles -> the matrix T taking moving-frame (body) components to fixed-frame ones.

    Args:
        euler: ``(B, 3)`` (phi, theta, psi) [rad].

    Returns:
        ``(B, 3, 3)`` T of seed eq. 8 / docs/physics.md §2 (A_i = T A_i,m).
    """
    return _rotation_batch(c64(euler))


def body_rates_to_euler_rates(euler: Array, pqr: Array) -> Array:
    """Body rates (p, q, r) [rad/s, body axes] -> Euler rates (phi', theta', psi') [rad/s].

    docs/physics.md §4: phi' = p + (q sin phi + r cos phi) tan theta, theta' = q cos phi - r sin
    phi, psi' = (q sin phi + r cos phi) / cos theta. Singular at theta = +-90 deg, which no motion
    base here reaches (pitch limits are a fraction of a radian).
    """
    euler = c64(euler)
    pqr = c64(pqr)
    return _euler_rates_batch(euler, pqr)


def euler_rates_to_body_rates(euler: Array, euler_rates: Array) -> Array:
    """Inverse of :func:`body_rates_to_euler_rates`: (phi', theta', psi') -> (p, q, r) [rad/s]."""
    return _body_rates_batch(c64(euler), c64(euler_rates))


def gravity_specific_force_body(euler: Array, g: float = G0) -> Array:
    """Specific force [m/s², body axes] of a body at rest with attitude ``euler``: f = -T^T g.

    Level and at rest this is (0, 0, -g): what an accelerometer at the pilot's head reads.
    """
    phi, theta = euler[:, 0], euler[:, 1]
    ct = np.cos(theta)
    out = np.empty((euler.shape[0], 3))
    out[:, 0] = g * np.sin(theta)
    out[:, 1] = -g * np.sin(phi) * ct
    out[:, 2] = -g * np.cos(phi) * ct
    return out


def specific_force_at_point(
    T: Array, accel_fixed: Array, omega_body: Array, alpha_body: Array, r_body: Array,
    g: float = G0,
) -> Array:
    """Specific force [m/s², body axes] at a point fixed in a moving body.

    Args:
        T: ``(B, 3, 3)`` body-to-fixed rotation.
        accel_fixed: ``(B, 3)`` acceleration of the body's reference point [m/s², fixed frame,
            z down].
        omega_body: ``(B, 3)`` angular rate [rad/s, body axes].
        alpha_body: ``(B, 3)`` angular acceleration [rad/s², body axes].
        r_body: ``(3,)`` or ``(B, 3)`` point relative to the reference point [m, body axes].
        g: gravitational acceleration [m/s²] (default standard gravity, 9.80665).

    Returns:
        f = T^T (a - g_vec) + alpha x r + omega x (omega x r), with g_vec = (0, 0, g) in the
        z-down fixed frame.
    """
    n = accel_fixed.shape[0]
    r = np.broadcast_to(np.asarray(r_body, dtype=np.float64), (n, 3))
    return _specific_force_batch(c64(T), c64(accel_fixed), c64(omega_body),
                                 c64(alpha_body), c64(r), float(g))

