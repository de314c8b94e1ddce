"""Sensor mounts on ``base_link``: their transforms, world poses and the ``/tf_static`` list."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from vinenav.recording import FRAMES
from vinenav.sim.scenario import Mount, Sensors
from vinenav.sim.vehicle import VehicleState
from vinenav.types import StaticTransform

Array = NDArray[np.float64]
# camera_link (x forward, y left, z up) -> optical frame (z forward, x right, y down)
R_LINK_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def mount_matrix(mount: Mount) -> Array:
    """``T_base_sensor`` (4, 4) of a mount (translation m, roll-pitch-yaw rad, fixed axes)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", mount.rpy_rad).as_matrix()
    T[:3, 3] = mount.xyz_m
    return T


def optical_matrix(camera_mount: Mount) -> Array:
    """``T_base_optical`` (4, 4): the camera mount followed by the optical-frame rotation."""
    T = mount_matrix(camera_mount)
    T[:3, :3] = T[:3, :3] @ R_LINK_OPTICAL
    return T


def base_matrix(state: VehicleState) -> Array:
    """``T_map_base`` (4, 4) of a vehicle state."""
    T = np.eye(4)
    T[:3, :3] = state.rotation
    T[:3, 3] = state.position_xyz
    return T


def static_transforms(sensors: Sensors) -> list[StaticTransform]:
    """``base_link`` → every sensor frame, as recorded on ``/tf_static``."""
    frames = [
        (FRAMES.imu, mount_matrix(sensors.imu.mount)),
        (FRAMES.gnss, mount_matrix(sensors.gnss.mount)),
        (FRAMES.laser, mount_matrix(sensors.lidar.mount)),
        (FRAMES.camera_link, mount_matrix(sensors.camera.mount)),
        (FRAMES.camera_optical, optical_matrix(sensors.camera.mount)),
    ]
    out = []
    for child, T in frames:
        quat = Rotation.from_matrix(T[:3, :3]).as_quat()
        out.append(StaticTransform(FRAMES.base_link, child, T[:3, 3].copy(), np.asarray(quat)))
    return out
