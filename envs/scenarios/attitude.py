"""A scenario's attitude as angles: periodic, wrapped, compared as rotations (docs/recordings.md).

Euler angles (phi, theta, psi) [rad], yaw-pitch-roll order, are periodic: a heading through
north jumps by 2 pi between two samples in a recorder's [0, 2 pi) convention, a full aileron roll
wraps phi at +-pi, and through theta = +-90 deg (a loop) phi and psi jump by pi while the attitude
itself moves smoothly. Everything here treats them as angles:

- :func:`principal_euler`: any real triple to the principal range (phi, psi in [-pi, pi],
  theta in [-pi/2, pi/2]) describing the same attitude; a triple already in it is kept bit for
  bit (so scenarios made before this rule keep their digests).
- :func:`window_rotations`: the attitude's change over a window as a rotation vector [rad, body
  axes at the window's start], from the rotation matrices, so no wrap and no gimbal lock makes a
  false change; compared by the plausibility check with the integral of the body rates.
- :func:`interpolate_euler`: the attitude at other times, through unit quaternions (sign made
  continuous, normalised linear interpolation), for resampling onto a regular grid.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from washout_gym.envs.physics.frames import rotation_matrix

Array = NDArray[np.float64]

PI = np.pi


def wrap_pi(x: Array) -> Array:
    """Angles [rad] into [-pi, pi)."""
    return np.mod(x + PI, 2.0 * PI) - PI


def principal_euler(att: Array) -> Array:
    """``(N, 3)`` Euler angles [rad] -> the same attitudes with phi, psi in [-pi, pi] and
    theta in [-pi/2, pi/2]; rows already in that range are returned unchanged (bit for bit)."""
    att = np.asarray(att, dtype=np.float64)
    phi, theta, psi = att[:, 0], att[:, 1], att[:, 2]
    out_of_range = (np.abs(phi) > PI) | (np.abs(theta) > PI / 2) | (np.abs(psi) > PI)
    if not out_of_range.any():
        return att
    th = wrap_pi(theta)
    flip = np.abs(th) > PI / 2            # (phi, theta, psi) = (phi + pi, pi - theta, psi + pi)
    th = np.where(flip, np.copysign(PI, th) - th, th)
    ph = wrap_pi(phi + np.where(flip, PI, 0.0))
    ps = wrap_pi(psi + np.where(flip, PI, 0.0))
    new = np.stack([ph, th, ps], axis=1)
    return np.where(out_of_range[:, None], new, att)


def window_rotations(att: Array, k: int) -> Array:
    """``(N - k, 3)`` rotation vectors [rad, body axes at sample i] of the attitude change from
    sample i to sample i + k: the axis-angle form of T_i^T T_(i+k), T the body -> fixed matrix.
    Exact for any change below pi; the integral of the body rates over the window is its
    first-order approximation."""
    T = rotation_matrix(np.ascontiguousarray(att, dtype=np.float64))
    d = np.einsum("nji,njk->nik", T[:-k], T[k:])            # T_i^T T_(i+k)
    s = 0.5 * np.stack([d[:, 2, 1] - d[:, 1, 2], d[:, 0, 2] - d[:, 2, 0],
                        d[:, 1, 0] - d[:, 0, 1]], axis=1)    # sin(angle) * axis
    sin_a = np.linalg.norm(s, axis=1)
    cos_a = np.clip(0.5 * (np.trace(d, axis1=1, axis2=2) - 1.0), -1.0, 1.0)
    angle = np.arctan2(sin_a, cos_a)
    scale = np.where(sin_a > 1e-12, angle / np.maximum(sin_a, 1e-300), 1.0)
    return s * scale[:, None]


def _euler_to_quaternion(att: Array) -> Array:
    """``(N, 4)`` unit quaternions (w, x, y, z) of yaw-pitch-roll Euler angles [rad]."""
    h = 0.5 * att
    cf, sf = np.cos(h[:, 0]), np.sin(h[:, 0])
    ct, st = np.cos(h[:, 1]), np.sin(h[:, 1])
    cp, sp = np.cos(h[:, 2]), np.sin(h[:, 2])
    return np.stack([cp * ct * cf + sp * st * sf, cp * ct * sf - sp * st * cf,
                     cp * st * cf + sp * ct * sf, sp * ct * cf - cp * st * sf], axis=1)


def _quaternion_to_euler(q: Array) -> Array:
    """Inverse of :func:`_euler_to_quaternion` (principal range)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    phi = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    psi = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([phi, theta, psi], axis=1)


def interpolate_euler(t_new: Array, t: Array, att: Array) -> Array:
    """The attitude ``att`` ``(N, 3)`` [rad] sampled at times ``t`` [s], at times ``t_new``
    [s]: quaternions made sign-continuous, interpolated linearly per component and normalised
    (the rotation between two samples is small, so this is slerp to second order)."""
    q = _euler_to_quaternion(np.asarray(att, dtype=np.float64))
    flips = np.concatenate([[False], np.sum(q[1:] * q[:-1], axis=1) < 0.0])
    q = q * np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)[:, None]
    qi = np.stack([np.interp(t_new, t, q[:, j]) for j in range(4)], axis=1)
    qi /= np.linalg.norm(qi, axis=1, keepdims=True)
    return _quaternion_to_euler(qi)
