"""geometry.py against scipy's Rotation on seeded random inputs."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from vinenav import geometry


def random_rotations(n: int, seed: int) -> Rotation:
    rng = np.random.default_rng(seed)
    rots = Rotation.random(n, random_state=rng)
    # Include tiny angles and angles near pi, where naive formulas lose precision.
    small = Rotation.from_rotvec(rng.normal(size=(n, 3)) * 1e-9)
    near_pi = Rotation.from_rotvec(
        (np.pi - 1e-7)
        * rng.normal(size=(n, 3))
        / np.linalg.norm(rng.normal(size=(n, 3)), axis=1)[:, None]
    )
    return Rotation.concatenate([rots, small, near_pi])


def test_rotation_angles_match_scipy_everywhere():
    rots = random_rotations(500, 3)
    expected = np.linalg.norm(rots.as_rotvec(), axis=1)
    got = geometry.rotation_angles(rots.as_matrix())
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-15)


def test_quaternion_products_compose_rotations():
    a, b = random_rotations(300, 5), random_rotations(300, 6)
    product = geometry.quat_products_xyzw(a.as_quat(), b.as_quat())
    np.testing.assert_allclose(
        Rotation.from_quat(product).as_matrix(), (a * b).as_matrix(), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.norm(product, axis=1), 1.0, atol=1e-12)


def test_inverse_and_relative_poses_round_trip():
    rng = np.random.default_rng(9)
    rots = Rotation.random(200, random_state=rng).as_matrix()
    poses = geometry.poses_from_parts(rng.normal(0, 100, (200, 3)), rots)
    identity = geometry.relative_poses(poses, poses)
    np.testing.assert_allclose(identity, np.broadcast_to(np.eye(4), identity.shape), atol=1e-12)
    np.testing.assert_allclose(geometry.inverse_poses(poses) @ poses, identity, atol=1e-12)


def test_quaternions_from_matrices_have_non_negative_w_and_unit_norm():
    rots = random_rotations(300, 11)
    quats = geometry.quats_xyzw_from_matrices(rots.as_matrix())
    assert np.all(quats[:, 3] >= 0.0)
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        geometry.matrices_from_quats_xyzw(quats), rots.as_matrix(), atol=1e-12
    )


def test_yaw_and_wrapping():
    yaws = np.linspace(-3.1, 3.1, 41)
    mats = Rotation.from_euler("ZYX", np.column_stack((yaws, 0.2 * yaws, -0.1 * yaws))).as_matrix()
    np.testing.assert_allclose(geometry.yaws_from_matrices(mats), yaws, atol=1e-12)
    wrapped = geometry.wrap_angle(yaws + 2 * np.pi * np.arange(-20, 21))
    np.testing.assert_allclose(wrapped, yaws, atol=1e-9)
    assert np.all((wrapped >= -np.pi) & (wrapped < np.pi))


def test_single_rotation_helpers_match_scipy():
    rng = np.random.default_rng(11)
    for rot in random_rotations(100, 5):
        rpy = rot.as_euler("ZYX")[::-1]  # scipy's intrinsic ZYX = Rz(yaw) Ry(pitch) Rx(roll)
        matrix = rot.as_matrix()
        np.testing.assert_allclose(geometry.rotation_from_rpy(*rpy), matrix, atol=1e-12)
        np.testing.assert_allclose(geometry.rpy_from_rotation(matrix), rpy, atol=1e-6)
        quat = geometry.quat_from_rpy(*rpy)
        assert quat[3] >= 0.0
        np.testing.assert_allclose(geometry.rotation_from_quat(3.0 * quat), matrix, atol=1e-12)
        rotvec = geometry.rotvec_from_quat(quat)
        np.testing.assert_allclose(rotvec, rot.as_rotvec(), atol=1e-6)
        back = geometry.quat_from_rotvec(rotvec)
        np.testing.assert_allclose(geometry.rotation_from_quat(back), matrix, atol=1e-12)
        product = geometry.quat_products_xyzw(quat, geometry.quat_conjugate(quat))
        np.testing.assert_allclose(product, [0.0, 0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_array_equal(geometry.rotation_from_quat(np.zeros(4)), np.eye(3))
    yaw = float(rng.uniform(-np.pi, np.pi))
    np.testing.assert_allclose(geometry.rotation_2d(yaw), geometry.yaw_rotation(yaw)[:2, :2])


def test_skew_is_the_cross_product_and_the_derivative_of_a_rotation():
    rng = np.random.default_rng(3)
    v, w = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(geometry.skew(v) @ w, np.cross(v, w), atol=1e-15)
    np.testing.assert_array_equal(geometry.skew(v), -geometry.skew(v).T)
    small = 1e-7 * rng.normal(size=3)  # Exp(δ) w ≈ w + δ × w
    turned = Rotation.from_rotvec(small).apply(w)
    np.testing.assert_allclose(turned - w, geometry.skew(small) @ w, atol=1e-13)
