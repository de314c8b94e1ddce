"""Synthetic trajectories for tests and benchmarks: smooth, 3-D, with known transforms."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from vinenav.types import Trajectory


def smooth_trajectory(
    n: int, rate_hz: float = 100.0, t0: float = 1000.0, name: str = "ref"
) -> Trajectory:
    """A ground-robot-like drive: a wavy loop in x-y with small z, roll and pitch, ~1 m/s."""
    t = t0 + np.arange(n) / rate_hz
    s = (t - t0) / 20.0
    positions = np.column_stack(
        (
            8.0 * np.sin(s) + 0.5 * np.sin(3.1 * s),
            5.0 * np.sin(2.0 * s) + 0.3 * np.cos(1.7 * s),
            0.2 * np.sin(0.7 * s),
        )
    )
    velocity = np.gradient(positions, axis=0)
    yaw = np.arctan2(velocity[:, 1], velocity[:, 0])
    roll = 0.05 * np.sin(5.0 * s)
    pitch = 0.04 * np.cos(4.0 * s)
    quats = Rotation.from_euler("ZYX", np.column_stack((yaw, pitch, roll))).as_quat()
    return Trajectory(t, positions, quats, name=name)


def transformed(
    traj: Trajectory,
    rotation: NDArray[np.float64],
    translation: NDArray[np.float64],
    scale: float = 1.0,
    name: str = "est",
) -> Trajectory:
    """``traj`` with every pose mapped by ``p ↦ s R p + t``, ``q ↦ R q``."""
    positions = scale * traj.positions_xyz @ rotation.T + translation
    rots = Rotation.from_matrix(rotation) * Rotation.from_quat(traj.quats_xyzw)
    return Trajectory(traj.stamps_s, positions, rots.as_quat(), name=name)


def noisy(
    traj: Trajectory,
    rng: np.random.Generator,
    sigma_m: float = 0.02,
    sigma_rad: float = 0.01,
    name: str = "est",
) -> Trajectory:
    """Gaussian position noise and small random rotation perturbations."""
    positions = traj.positions_xyz + rng.normal(0.0, sigma_m, traj.positions_xyz.shape)
    perturb = Rotation.from_rotvec(rng.normal(0.0, sigma_rad, (len(traj), 3)))
    quats = (Rotation.from_quat(traj.quats_xyzw) * perturb).as_quat()
    return Trajectory(traj.stamps_s, positions, quats, name=name)


def random_rotation(rng: np.random.Generator) -> NDArray[np.float64]:
    """A uniformly random rotation matrix."""
    return Rotation.random(random_state=rng).as_matrix()


def write_tum_plain(traj: Trajectory, path: str) -> None:
    """Write a TUM file with numpy only (full precision), independent of vinenav's writer."""
    assert traj.stamps_s is not None
    data = np.column_stack((traj.stamps_s, traj.positions_xyz, traj.quats_xyzw))
    np.savetxt(path, data, fmt="%.17g", header="timestamp tx ty tz qx qy qz qw")
