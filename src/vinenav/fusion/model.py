"""State layout and the omnidirectional 3-D kinematic model shared by the EKF and the UKF.

The state ``x`` has 15 entries (``STATE_SIZE``), in robot_localization's order::

    0 x   1 y   2 z          position of base_link in the world frame, m
    3 roll 4 pitch 5 yaw     orientation of base_link in the world frame (ZYX Euler), rad
    6 vx  7 vy  8 vz         linear velocity in the body frame, m/s
    9 vroll 10 vpitch 11 vyaw  angular velocity in the body frame, rad/s
    12 ax 13 ay 14 az        linear acceleration in the body frame, m/s²

Over a step ``dt`` the body velocity and acceleration are held (``v += a dt``), the position
moves by the body displacement ``u = v dt + a dt²/2`` rotated into the world by ``R(roll, pitch,
yaw) = Rz Ry Rx``, and the Euler angles move by ``E(roll, pitch) w dt`` where ``E`` maps body
rates to Euler-angle rates. Written as ``x' = F(x) x`` with ``F`` the transfer matrix; the
Jacobian ``J = d(F(x) x)/dx`` adds the derivatives of ``R`` and ``E`` with respect to the angles.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from vinenav.filter_params import STATE_SIZE

Array = NDArray[np.float64]

X, Y, Z, ROLL, PITCH, YAW = 0, 1, 2, 3, 4, 5
VX, VY, VZ, VROLL, VPITCH, VYAW = 6, 7, 8, 9, 10, 11
AX, AY, AZ = 12, 13, 14
ANGLES = (ROLL, PITCH, YAW)
POSE = slice(0, 6)
TWIST = slice(6, 12)
TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """``angle`` (rad) wrapped to [-pi, pi]."""
    if -math.pi <= angle <= math.pi:
        return angle
    return (angle + math.pi) % TWO_PI - math.pi


def _entries(rows: range, cols: range) -> list[int]:
    return [r * STATE_SIZE + c for r in rows for c in cols]


# Flat positions (row * 15 + col) of the entries of F and J that depend on x or dt, in the order
# of the values :func:`predict_state` returns. Every other entry is constant: the identity
# pattern, 0 elsewhere (J[2, 5] and J[4, 9] are 0 too but listed as parts of their blocks).
# The first TRANSFER_ENTRIES.size ones are F's (shared with J): R dt, R dt²/2, E dt, dt.
TRANSFER_ENTRIES = np.array(
    _entries(range(0, 3), range(6, 9))  # dp/dv = R dt
    + _entries(range(0, 3), range(12, 15))  # dp/da = R dt²/2
    + _entries(range(3, 6), range(9, 12))  # d(angles)/dw = E dt
    + [6 * 15 + 12, 7 * 15 + 13, 8 * 15 + 14],  # dv/da = dt
    dtype=np.intp,
)
JACOBIAN_ENTRIES = np.concatenate(
    (
        TRANSFER_ENTRIES,
        _entries(range(0, 3), range(3, 5)),  # dp/d(roll, pitch), row by row
        np.array([0 * 15 + 5, 1 * 15 + 5]),  # dp/dyaw (J[2, 5] = 0)
        np.array([3 * 15 + 3, 4 * 15 + 3, 5 * 15 + 3, 3 * 15 + 4, 5 * 15 + 4]),  # d(angles)/d(r, p)
    )
).astype(np.intp)


def predict_state(x: list[float], dt: float) -> tuple[list[float], list[float]]:
    """The model on Python floats: ``x' = F(x) x`` (angles not wrapped) and ``J``'s entries.

    Args:
        x: the 15 state values (``x.tolist()``).
        dt: the step, seconds.

    Returns:
        ``x'`` (15 floats) and the values of ``F``/``J`` at :data:`JACOBIAN_ENTRIES` (the first
        ``len(TRANSFER_ENTRIES)`` of them are ``F``'s). Scalar trigonometry on floats is much
        cheaper than numpy calls on 3-vectors; the formulas are those of the module docstring.
    """
    px, py, pz, roll, pitch, yaw, vx, vy, vz, wr, wp, wy, ax, ay, az = x
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    sy, cy = math.sin(yaw), math.cos(yaw)
    cpi = 1.0 / cp if abs(cp) > 1e-12 else math.copysign(1e12, cp)
    tp = sp * cpi
    # R = Rz Ry Rx, row by row.
    r00, r01, r02 = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    r10, r11, r12 = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    r20, r21, r22 = -sp, cp * sr, cp * cr
    half_dt2 = 0.5 * dt * dt
    # Body displacement u = v dt + a dt²/2 and its world image R u.
    ux, uy, uz = vx * dt + ax * half_dt2, vy * dt + ay * half_dt2, vz * dt + az * half_dt2
    wx_ = r00 * ux + r01 * uy + r02 * uz
    wy_ = r10 * ux + r11 * uy + r12 * uz
    wz_ = r20 * ux + r21 * uy + r22 * uz
    # Euler-angle increments E w dt; q = (sr wp + cr wy) dt appears in the roll and yaw rows.
    wrd, wpd, wyd = wr * dt, wp * dt, wy * dt
    q = sr * wpd + cr * wyd
    x_new = [
        px + wx_, py + wy_, pz + wz_,
        roll + wrd + q * tp, pitch + cr * wpd - sr * wyd, yaw + q * cpi,
        vx + ax * dt, vy + ay * dt, vz + az * dt,
        wr, wp, wy, ax, ay, az,
    ]  # fmt: skip
    # dp'/droll = R [e_x]x u = R (0, -uz, uy); dp'/dpitch = Rz Ry [e_y]x Rx u (e0, 0, e2);
    # dp'/dyaw = [e_z]x R u = (-(R u)_y, (R u)_x, 0).
    e0, e2 = sr * uy + cr * uz, -ux
    jac = [
        r00 * dt, r01 * dt, r02 * dt, r10 * dt, r11 * dt, r12 * dt, r20 * dt, r21 * dt, r22 * dt,
        r00 * half_dt2, r01 * half_dt2, r02 * half_dt2,
        r10 * half_dt2, r11 * half_dt2, r12 * half_dt2,
        r20 * half_dt2, r21 * half_dt2, r22 * half_dt2,
        dt, sr * tp * dt, cr * tp * dt, 0.0, cr * dt, -sr * dt, 0.0, sr * cpi * dt, cr * cpi * dt,
        dt, dt, dt,
        r02 * uy - r01 * uz, cy * cp * e0 + cy * sp * e2,
        r12 * uy - r11 * uz, sy * cp * e0 + sy * sp * e2,
        r22 * uy - r21 * uz, -sp * e0 + cp * e2,
        -wy_, wx_,
        # d(angles')/d(roll, pitch): derivatives of E w dt.
        1.0 + (cr * tp * wpd - sr * tp * wyd), -sr * wpd - cr * wyd,
        cr * cpi * wpd - sr * cpi * wyd, q * cpi * cpi, q * tp * cpi,
    ]  # fmt: skip
    return x_new, jac


def transfer_and_jacobian(x: Array, dt: float, F: Array, J: Array) -> None:
    """Fill the transfer matrix ``F`` (x' = F x) and its Jacobian ``J`` at ``x`` over ``dt`` s.

    ``F`` and ``J`` are (15, 15) work arrays overwritten in place (their entries outside the
    model's blocks must already hold the identity pattern, as :func:`new_transfer` gives).
    """
    _, jac = predict_state(x.tolist(), dt)
    F.put(TRANSFER_ENTRIES, jac[: TRANSFER_ENTRIES.size])
    J.put(JACOBIAN_ENTRIES, jac)


def new_transfer() -> Array:
    """A (15, 15) identity work array for :func:`transfer_and_jacobian`."""
    return np.eye(STATE_SIZE)


def propagate_states(states: Array, dt: float) -> Array:
    """Each row of ``states`` (n, 15) moved forward ``dt`` s by the model (a new array).

    Angles are not wrapped, so that rows near +-pi stay continuous for averaging (sigma points).
    """
    out = states.copy()
    roll, pitch, yaw = states[:, ROLL], states[:, PITCH], states[:, YAW]
    sr, cr = np.sin(roll), np.cos(roll)
    sp, cp = np.sin(pitch), np.cos(pitch)
    sy, cy = np.sin(yaw), np.cos(yaw)
    cp_safe = np.where(np.abs(cp) > 1e-12, cp, np.copysign(1e-12, cp))
    half_dt2 = 0.5 * dt * dt
    u = states[:, 6:9] * dt + states[:, 12:15] * half_dt2
    ux, uy, uz = u[:, 0], u[:, 1], u[:, 2]
    out[:, X] += cy * cp * ux + (cy * sp * sr - sy * cr) * uy + (cy * sp * cr + sy * sr) * uz
    out[:, Y] += sy * cp * ux + (sy * sp * sr + cy * cr) * uy + (sy * sp * cr - cy * sr) * uz
    out[:, Z] += -sp * ux + cp * sr * uy + cp * cr * uz
    wr, wp, wy = states[:, VROLL] * dt, states[:, VPITCH] * dt, states[:, VYAW] * dt
    out[:, ROLL] += wr + (sr * wp + cr * wy) * sp / cp_safe
    out[:, PITCH] += cr * wp - sr * wy
    out[:, YAW] += (sr * wp + cr * wy) / cp_safe
    out[:, 6:9] += states[:, 12:15] * dt
    return out


def control_acceleration(
    velocity: float,
    command: float,
    acceleration_limit: float,
    acceleration_gain: float,
    deceleration_limit: float,
    deceleration_gain: float,
) -> float:
    """Acceleration (m/s² or rad/s²) that drives ``velocity`` toward the commanded ``command``.

    A command of the opposite sign to the velocity is treated as "stop first" (target 0); moving
    toward a smaller speed uses the deceleration gain and limit, otherwise the acceleration ones.
    The result is ``gain * (command - velocity)`` clipped to ``[-limit, limit]``.
    """
    error = command - velocity
    keeps_direction = abs(error) <= abs(command) + 0.01
    target = command if keeps_direction else 0.0
    slowing = abs(target) < abs(velocity)
    gain = deceleration_gain if slowing else acceleration_gain
    limit = deceleration_limit if slowing else acceleration_limit
    return max(-limit, min(limit, gain * error))
