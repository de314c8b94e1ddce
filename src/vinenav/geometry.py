"""vinenav's one rotation toolbox: SO(3)/SE(3) helpers in plain numpy, batched over leading axes,
and single-rotation ones (roll/pitch/yaw, rotation vectors, 2-D) for per-message loops.

The quaternion/matrix conversions are the textbook formulas (Shepperd's method for matrix to
quaternion), checked against :class:`scipy.spatial.transform.Rotation` in the tests; they are
written here because importing ``scipy.spatial`` costs about 0.4 s, half the start-up time of
every ``vinenav`` command, because they are faster on millions of poses, and because scipy's
``Rotation`` costs tens of microseconds per call on one rotation where the filter and the
simulator make tens of thousands. The roll/pitch/yaw formulas are robot_localization's (tf2's
``Matrix3x3::setRPY``/``getRPY``), which its regression tests pin to 1e-9.

Conventions: quaternions are ``quat_xyzw`` (scipy's order, as in ROS messages), Hamilton product,
active rotations; roll/pitch/yaw are ZYX Euler angles, ``R = Rz(yaw) Ry(pitch) Rx(roll)`` taking
body-frame vectors to the parent (world) frame (REP-103); homogeneous transforms are ``T_a_b``
(4x4) taking points from frame ``b`` to frame ``a``; angles in radians.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def check_points(points: Array, name: str = "points") -> Array:
    """Return ``points`` as a float64 (N, 3) array or raise ``ValueError`` naming the shape."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    return arr


def check_quats_xyzw(quats: Array, name: str = "quat_xyzw") -> Array:
    """Return unit quaternions (N, 4) in xyzw order; raise ``ValueError`` on shape or zero norm."""
    arr = np.asarray(quats, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(f"{name} must have shape (N, 4), got {arr.shape}")
    norms = np.sqrt(np.einsum("ij,ij->i", arr, arr))
    if np.any(~np.isfinite(norms)) or np.any(norms < 1e-12):
        raise ValueError(f"{name} holds zero-norm or non-finite quaternions")
    # Quaternions that are unit to within rounding are kept bit for bit (files round-trip).
    unit = np.abs(norms - 1.0) <= 4.0 * np.finfo(np.float64).eps
    return np.where(unit[:, None], arr, arr / norms[:, None])


def matrices_from_quats_xyzw(quats_xyzw: Array) -> Array:
    """Rotation matrices (N, 3, 3) from quaternions (N, 4), xyzw order (normalised first)."""
    q = np.asarray(quats_xyzw, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, xw, yw, zw = x * y, x * z, y * z, x * w, y * w, z * w
    rows = (
        (1.0 - 2.0 * (yy + zz), 2.0 * (xy - zw), 2.0 * (xz + yw)),
        (2.0 * (xy + zw), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - xw)),
        (2.0 * (xz - yw), 2.0 * (yz + xw), 1.0 - 2.0 * (xx + yy)),
    )
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def quats_xyzw_from_matrices(rotations: Array) -> Array:
    """Unit quaternions (N, 4), xyzw order with w >= 0, from rotation matrices (N, 3, 3).

    Shepperd's method: build the quaternion from the largest of ``tr R`` and the diagonal, which
    keeps the division well conditioned; slightly non-orthonormal input (9-digit files) yields the
    quaternion of a nearby rotation.
    """
    r = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    r00, r11, r22 = r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]
    trace = r00 + r11 + r22
    choice = np.argmax(np.stack((r00, r11, r22, trace), axis=1), axis=1)
    quats = np.empty((r.shape[0], 4))
    for axis in range(3):
        rows = choice == axis
        a, b, c = axis, (axis + 1) % 3, (axis + 2) % 3
        m = r[rows]
        quats[rows, a] = 1.0 + 2.0 * m[:, a, a] - trace[rows]
        quats[rows, b] = m[:, a, b] + m[:, b, a]
        quats[rows, c] = m[:, a, c] + m[:, c, a]
        quats[rows, 3] = m[:, c, b] - m[:, b, c]
    rows = choice == 3
    m = r[rows]
    quats[rows, 0] = m[:, 2, 1] - m[:, 1, 2]
    quats[rows, 1] = m[:, 0, 2] - m[:, 2, 0]
    quats[rows, 2] = m[:, 1, 0] - m[:, 0, 1]
    quats[rows, 3] = 1.0 + trace[rows]
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    quats *= np.where(quats[:, 3] < 0.0, -1.0, 1.0)[:, None]
    return quats


def poses_from_parts(positions_xyz: Array, rotations: Array) -> Array:
    """Homogeneous transforms (N, 4, 4) from positions (N, 3) and rotation matrices (N, 3, 3)."""
    n = positions_xyz.shape[0]
    poses = np.zeros((n, 4, 4))
    poses[:, :3, :3] = rotations
    poses[:, :3, 3] = positions_xyz
    poses[:, 3, 3] = 1.0
    return poses


def inverse_poses(poses: Array) -> Array:
    """Inverse of rigid transforms (…, 4, 4) using ``R^T`` and ``-R^T t``."""
    rot_t = np.swapaxes(poses[..., :3, :3], -1, -2)
    inv = np.zeros_like(poses)
    inv[..., :3, :3] = rot_t
    inv[..., :3, 3] = -np.einsum("...ij,...j->...i", rot_t, poses[..., :3, 3])
    inv[..., 3, 3] = 1.0
    return inv


def relative_poses(poses_a: Array, poses_b: Array) -> Array:
    """``inv(A) @ B`` for stacks of rigid transforms (…, 4, 4)."""
    return inverse_poses(poses_a) @ poses_b


def rotation_angles(rotations: Array) -> Array:
    """Angle (rad, in [0, pi]) of the logarithm of each rotation matrix (…, 3, 3).

    ``atan2(‖vee(R − Rᵀ)‖ / 2, (tr R − 1) / 2)``: accurate near 0 and near pi alike (unlike
    ``arccos`` of the trace), for orthonormal ``R``.
    """
    r = np.asarray(rotations, dtype=np.float64)
    sin_axis = np.stack(
        (r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]),
        axis=-1,
    )
    sin_angle = 0.5 * np.linalg.norm(sin_axis, axis=-1)
    cos_angle = 0.5 * (r[..., 0, 0] + r[..., 1, 1] + r[..., 2, 2] - 1.0)
    return np.asarray(np.arctan2(sin_angle, cos_angle), dtype=np.float64)


def quat_products_xyzw(left_xyzw: Array, right_xyzw: Array) -> Array:
    """Hamilton products ``left ⊗ right`` of quaternions in xyzw order (broadcasting over rows);
    the rotation ``R(left) @ R(right)``."""
    x1, y1, z1, w1 = np.moveaxis(np.asarray(left_xyzw, dtype=np.float64), -1, 0)
    x2, y2, z2, w2 = np.moveaxis(np.asarray(right_xyzw, dtype=np.float64), -1, 0)
    return np.stack(
        (
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ),
        axis=-1,
    )


def yaw_rotation(yaw_rad: float) -> Array:
    """Rotation matrix (3, 3) about +z by ``yaw_rad``."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaws_from_matrices(rotations: Array) -> Array:
    """Yaw (rad, wrapped to (-pi, pi]) of ZYX Euler angles for rotation matrices (N, 3, 3)."""
    return np.arctan2(rotations[..., 1, 0], rotations[..., 0, 0])


def yaws_from_quats_xyzw(quats_xyzw: Array) -> Array:
    """Yaw (rad, in (-pi, pi]) of ZYX Euler angles for unit quaternions (…, 4), xyzw order:
    ``atan2(2 (w z + x y), 1 - 2 (y² + z²))``."""
    q = np.asarray(quats_xyzw, dtype=np.float64)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.asarray(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y**2 + z**2)), np.float64)


def wrap_angle(angles: Array) -> Array:
    """Wrap angles (rad) to [-pi, pi)."""
    return (np.asarray(angles) + np.pi) % (2.0 * np.pi) - np.pi


def skew(vector: Array) -> Array:
    """The cross-product matrix ``[v]×`` of a 3-vector: ``skew(v) @ w == np.cross(v, w)``."""
    x, y, z = (float(c) for c in vector)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rotation_2d(yaw_rad: float) -> Array:
    """The 2×2 rotation by ``yaw_rad`` (rad, counter-clockwise)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.array([[c, -s], [s, c]])


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> Array:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` (3, 3): body-frame vectors to world-frame vectors.

    Angles in radians (ZYX Euler, REP-103).
    """
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    sy, cy = math.sin(yaw), math.cos(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rpy_from_rotation(rot: Array) -> tuple[float, float, float]:
    """ZYX Euler angles (roll, pitch, yaw), rad, of a rotation matrix (3, 3); pitch in
    [-pi/2, pi/2], roll and yaw in (-pi, pi]."""
    pitch = math.asin(max(-1.0, min(1.0, -float(rot[2, 0]))))
    roll = math.atan2(float(rot[2, 1]), float(rot[2, 2]))
    yaw = math.atan2(float(rot[1, 0]), float(rot[0, 0]))
    return roll, pitch, yaw


def rotation_from_quat(quat_xyzw: Array) -> Array:
    """Rotation matrix (3, 3) of one quaternion xyzw (normalised here; zero-norm or non-finite
    gives the identity)."""
    qx, qy, qz, qw = np.asarray(quat_xyzw, dtype=np.float64).reshape(4).tolist()
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if not n > 1e-12 or not math.isfinite(n):
        return np.eye(3)
    qx, qy, qz, qw = qx / n, qy / n, qz / n, qw / n
    return np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> Array:
    """Quaternion xyzw (4,), ``w >= 0``, of ``Rz(yaw) Ry(pitch) Rx(roll)`` (ZYX Euler, rad)."""
    hr, hp, hy = 0.5 * roll, 0.5 * pitch, 0.5 * yaw
    sr, cr = math.sin(hr), math.cos(hr)
    sp, cp = math.sin(hp), math.cos(hp)
    sy, cy = math.sin(hy), math.cos(hy)
    quat = np.array(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )
    return -quat if quat[3] < 0.0 else quat


def quat_conjugate(quat_xyzw: Array) -> Array:
    """The inverse (4,) of one unit quaternion xyzw."""
    return np.array([-quat_xyzw[0], -quat_xyzw[1], -quat_xyzw[2], quat_xyzw[3]])


def rotvec_from_quat(quat_xyzw: Array) -> Array:
    """Rotation vector (3,) (axis · angle, rad, angle in [0, pi]) of one unit quaternion xyzw."""
    v = np.asarray(quat_xyzw[:3], dtype=np.float64)
    w = float(quat_xyzw[3])
    if w < 0.0:
        v, w = -v, -w
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return np.asarray(2.0 * v)
    return np.asarray(v * (2.0 * math.atan2(s, w) / s))


def quat_from_rotvec(rotvec: Array) -> Array:
    """Unit quaternion xyzw (4,) of one rotation vector (3,) (axis · angle, rad)."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return np.array([0.5 * rotvec[0], 0.5 * rotvec[1], 0.5 * rotvec[2], 1.0])
    s = math.sin(0.5 * angle) / angle
    return np.array([rotvec[0] * s, rotvec[1] * s, rotvec[2] * s, math.cos(0.5 * angle)])
