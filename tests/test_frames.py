"""Frames and rotations (docs/physics.md §2)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from washout_gym.envs.physics.frames import (
    body_rates_to_euler_rates,
    euler_rates_to_body_rates,
    gravity_specific_force_body,
    rotation_matrix,
    specific_force_at_point,
)
from washout_gym.envs.util.units import G0

angles = st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), st.floats(-3.1, 3.1))


def _rz(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def _ry(a: float) -> np.ndarray:
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def _rx(a: float) -> np.ndarray:
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


@settings(max_examples=60, deadline=None)
@given(angles)
def test_T_is_yaw_pitch_roll_product_and_orthonormal(e: tuple[float, float, float]) -> None:
    phi, theta, psi = e
    T = rotation_matrix(np.array([e]))[0]
    np.testing.assert_allclose(T, _rz(psi) @ _ry(theta) @ _rx(phi), atol=1e-12)
    np.testing.assert_allclose(T.T @ T, np.eye(3), atol=1e-12)
    assert np.linalg.det(T) > 0


@settings(max_examples=60, deadline=None)
@given(angles, st.tuples(*[st.floats(-2, 2)] * 3))
def test_euler_rate_transform_round_trip(e: tuple, pqr: tuple) -> None:
    E = np.array([e])
    w = np.array([pqr])
    np.testing.assert_allclose(euler_rates_to_body_rates(E, body_rates_to_euler_rates(E, w)), w,
                               atol=1e-9)


def test_euler_rates_match_finite_difference_of_T() -> None:
    e = np.array([[0.2, -0.3, 0.5]])
    de = np.array([[0.05, -0.02, 0.1]])
    h = 1e-6
    dT = (rotation_matrix(e + h * de)[0] - rotation_matrix(e - h * de)[0]) / (2 * h)
    W = rotation_matrix(e)[0].T @ dT  # skew matrix of body rates
    pqr = np.array([W[2, 1], W[0, 2], W[1, 0]])
    np.testing.assert_allclose(euler_rates_to_body_rates(e, de)[0], pqr, atol=1e-8)


def test_specific_force_at_rest_level_and_tilted() -> None:
    level = np.zeros((1, 3))
    np.testing.assert_allclose(gravity_specific_force_body(level)[0], [0, 0, -G0])
    T = rotation_matrix(level)
    f = specific_force_at_point(T, np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)),
                                np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(f[0], [0, 0, -G0])
    nose_up = np.array([[0.0, 0.1, 0.0]])
    f = gravity_specific_force_body(nose_up)[0]
    assert f[0] > 0  # nose-up tilt feels like a forward push (docs/physics.md §2)
    right = np.array([[0.1, 0.0, 0.0]])
    assert gravity_specific_force_body(right)[0][1] < 0
    Tt = rotation_matrix(nose_up)
    f2 = specific_force_at_point(Tt, np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)),
                                 np.zeros(3))
    np.testing.assert_allclose(f2[0], f, atol=1e-12)


def test_specific_force_includes_rotation_terms() -> None:
    T = rotation_matrix(np.zeros((1, 3)))
    r = np.array([1.0, 0.0, 0.0])
    w = np.array([[0.0, 0.0, 2.0]])  # yaw rate: centripetal -w^2 r
    f = specific_force_at_point(T, np.zeros((1, 3)), w, np.zeros((1, 3)), r)
    np.testing.assert_allclose(f[0], [-4.0, 0.0, -G0])
    alpha = np.array([[0.0, 0.0, 3.0]])  # yaw acceleration: tangential alpha x r
    f = specific_force_at_point(T, np.zeros((1, 3)), np.zeros((1, 3)), alpha, r)
    np.testing.assert_allclose(f[0], [0.0, 3.0, -G0])
