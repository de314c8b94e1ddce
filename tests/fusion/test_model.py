"""The kinematic model: transfer matrix, Jacobian, batched propagation, rotations, control."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vinenav import geometry
from vinenav.fusion import model


def random_state(rng):
    x = rng.normal(size=15)
    x[model.PITCH] = rng.uniform(-1.2, 1.2)
    return x


def f(x, dt):
    F = model.new_transfer()
    J = model.new_transfer()
    model.transfer_and_jacobian(x, dt, F, J)
    return F @ x


@pytest.mark.parametrize("seed", range(5))
def test_jacobian_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    x, dt = random_state(rng), 0.05
    F, J = model.new_transfer(), model.new_transfer()
    model.transfer_and_jacobian(x, dt, F, J)
    numeric = np.zeros((15, 15))
    h = 1e-6
    for j in range(15):
        step = np.zeros(15)
        step[j] = h
        numeric[:, j] = (f(x + step, dt) - f(x - step, dt)) / (2 * h)
    np.testing.assert_allclose(J, numeric, atol=1e-7)


@pytest.mark.parametrize("seed", range(3))
def test_batched_propagation_matches_transfer_matrix(seed):
    rng = np.random.default_rng(seed)
    states = np.array([random_state(rng) for _ in range(4)])
    out = model.propagate_states(states, 0.1)
    for row, x in zip(out, states, strict=True):
        np.testing.assert_allclose(row, f(x, 0.1), atol=1e-12)


def test_straight_line_along_yaw():
    x = np.zeros(15)
    x[model.YAW] = math.pi / 2
    x[model.VX] = 2.0
    moved = f(x, 0.5)
    np.testing.assert_allclose(moved[:3], [0.0, 1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_rotation_quaternion_rpy_round_trip(seed):
    rng = np.random.default_rng(seed)
    rpy = (rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3))
    q = geometry.quat_from_rpy(*rpy)
    R = geometry.rotation_from_quat(q)
    np.testing.assert_allclose(R, geometry.rotation_from_rpy(*rpy), atol=1e-12)
    np.testing.assert_allclose(geometry.rpy_from_rotation(R), rpy, atol=1e-9)


def test_wrap_angle():
    assert model.wrap_angle(3 * math.pi) == pytest.approx(-math.pi) or model.wrap_angle(
        3 * math.pi
    ) == pytest.approx(math.pi)
    assert model.wrap_angle(0.5) == 0.5
    assert model.wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * math.pi)


def test_control_acceleration_limits_and_direction():
    # Accelerating toward a larger command: gain * error, clipped by the acceleration limit.
    assert model.control_acceleration(0.0, 1.0, 0.5, 2.0, 0.3, 1.0) == 0.5
    assert model.control_acceleration(0.9, 1.0, 0.5, 2.0, 0.3, 1.0) == pytest.approx(0.2)
    # Slowing down uses the deceleration limit.
    assert model.control_acceleration(1.0, 0.0, 0.5, 2.0, 0.3, 1.0) == -0.3


@pytest.mark.parametrize("seed", range(5))
def test_float_prediction_matches_transfer_matrix_and_jacobian(seed):
    """predict_state (floats, used by the EKF) is F x, and its entries are J's non-constant ones."""
    rng = np.random.default_rng(seed)
    x, dt = random_state(rng), rng.uniform(0.001, 0.5)
    F, J = model.new_transfer(), model.new_transfer()
    model.transfer_and_jacobian(x, dt, F, J)
    x_new, jac = model.predict_state(x.tolist(), dt)
    np.testing.assert_allclose(x_new, F @ x, rtol=0, atol=1e-12)
    assert J.reshape(-1)[model.JACOBIAN_ENTRIES].tolist() == jac
    # Every other entry of J is the identity pattern; F's non-constant entries are J's first ones.
    rest = np.ones(225, dtype=bool)
    rest[model.JACOBIAN_ENTRIES] = False
    np.testing.assert_array_equal(J.reshape(-1)[rest], np.eye(15).reshape(-1)[rest])
    np.testing.assert_array_equal(
        F.reshape(-1)[model.TRANSFER_ENTRIES], jac[: model.TRANSFER_ENTRIES.size]
    )
