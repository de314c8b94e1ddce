"""Single-rotation quaternion helpers (xyzw) for the simulator's inner loop.

scipy's :class:`~scipy.spatial.transform.Rotation` costs tens of microseconds per call on one
rotation; the loop makes tens of thousands of them, so these few are written out in plain numpy.
Conventions as :mod:`vinenav.geometry`: ``q = (x, y, z, w)``, Hamilton product, active rotations.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> Array:
    """Quaternion of ``Rz(yaw) · Ry(pitch) · Rx(roll)`` (REP-103 roll, pitch, yaw), radians."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return np.array([
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ])  # fmt: skip


def matrix_from_quat(q: Array) -> Array:
    """(3, 3) rotation matrix of a unit quaternion."""
    x, y, z, w = (float(v) for v in q)
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
    ])  # fmt: skip


def quat_multiply(a: Array, b: Array) -> Array:
    """Hamilton product ``a ⊗ b`` (rotation ``b`` first, then ``a``)."""
    ax, ay, az, aw = (float(v) for v in a)
    bx, by, bz, bw = (float(v) for v in b)
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])  # fmt: skip


def quat_conjugate(q: Array) -> Array:
    """The inverse of a unit quaternion."""
    return np.array([-q[0], -q[1], -q[2], q[3]])


def rotvec_from_quat(q: Array) -> Array:
    """Rotation vector (axis · angle, rad) of a unit quaternion, angle in [0, π]."""
    v = np.asarray(q[:3], dtype=np.float64)
    w = float(q[3])
    if w < 0.0:
        v, w = -v, -w
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return np.asarray(2.0 * v)
    return np.asarray(v * (2.0 * math.atan2(s, w) / s))


def quat_from_rotvec(r: Array) -> Array:
    """Unit quaternion of a rotation vector (rad)."""
    angle = float(np.linalg.norm(r))
    if angle < 1e-12:
        return np.array([0.5 * r[0], 0.5 * r[1], 0.5 * r[2], 1.0])
    s = math.sin(0.5 * angle) / angle
    return np.array([r[0] * s, r[1] * s, r[2] * s, math.cos(0.5 * angle)])


def quat_from_matrix(R: Array) -> Array:
    """Unit quaternion (w >= 0) of a rotation matrix (Shepperd's method)."""
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s]
    out = np.array(q, dtype=np.float64)
    out /= np.linalg.norm(out)
    return out if out[3] >= 0.0 else -out
