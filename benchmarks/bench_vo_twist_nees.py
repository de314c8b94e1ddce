"""How well the visual odometry's motion covariance describes its real error, on the simulator.

Data: the ``thesis_straight`` and ``row_uturn_short`` presets recorded by ``vinenav simulate``
(default seed) into a temporary folder, tracked by ``vinenav vo`` with its defaults. For each
frame tracked after a tracked frame, the estimated camera motion since the previous frame is
compared with the true one (the simulator's ``/ground_truth/odom`` base pose, linearly and
spherically interpolated to the frame's stamp, times the camera mount): translation error in the
previous camera frame (m) and rotation error (rotation vector of ``T_true⁻¹ T_est``, rad) are
scored against the frame's ``motion_covariance`` (the covariance the twist carries, before the
division by dt²).

Printed: mean NEES of the linear and of the angular part per preset (3 expected when the
covariance is right; above 3 it is too confident). Last line: ``vo_twist_nees_max <largest of
the four> nees``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from vinenav.geometry import inverse_poses
from vinenav.io.rosbag.poses import read_pose_topic
from vinenav.odometry.visual.tracker import TrackStatus
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.pipeline.vo import VoRequest, run_vo
from vinenav.types import Trajectory

Array = NDArray[np.float64]
PRESETS = ("thesis_straight", "row_uturn_short")


def poses_at(truth: Trajectory, stamps_s: Array) -> Array:
    """(N, 4, 4) poses of ``truth`` at ``stamps_s``, interpolated between its two nearest."""
    if truth.stamps_s is None:
        raise ValueError("the ground truth has no stamps")
    ts = truth.stamps_s
    after = np.clip(np.searchsorted(ts, stamps_s), 1, ts.size - 1)
    out = np.tile(np.eye(4), (stamps_s.size, 1, 1))
    for k, (stamp, j) in enumerate(zip(stamps_s, after, strict=True)):
        a = float(np.clip((stamp - ts[j - 1]) / (ts[j] - ts[j - 1]), 0.0, 1.0))
        out[k, :3, 3] = (1.0 - a) * truth.positions_xyz[j - 1] + a * truth.positions_xyz[j]
        pair = Rotation.from_quat(truth.quats_xyzw[j - 1 : j + 1])
        out[k, :3, :3] = Slerp([0.0, 1.0], pair)(a).as_matrix()
    return out


def mean_nees(bag: Path) -> tuple[float, float]:
    """Mean NEES of the linear and angular parts of the frame-to-frame motion of ``bag``."""
    outcome = run_vo(VoRequest(bag))
    truth = read_pose_topic(bag, "/ground_truth/odom")
    results = outcome.results
    stamps = np.array([r.stamp_s for r in results])
    T_true = poses_at(truth, stamps) @ outcome.T_base_cam
    T_est = np.stack([r.T_odom_cam for r in results])
    linear, angular = [], []
    for k in range(1, len(results)):
        if results[k].status is not TrackStatus.TRACKED:
            continue
        if results[k - 1].status is TrackStatus.LOST:
            continue
        true_step = inverse_poses(T_true[k - 1]) @ T_true[k]
        est_step = inverse_poses(T_est[k - 1]) @ T_est[k]
        e_t = est_step[:3, 3] - true_step[:3, 3]
        e_r = Rotation.from_matrix((inverse_poses(true_step) @ est_step)[:3, :3]).as_rotvec()
        cov = results[k].motion_covariance
        linear.append(float(e_t @ np.linalg.solve(cov[:3, :3], e_t)))
        angular.append(float(e_r @ np.linalg.solve(cov[3:, 3:], e_r)))
    return float(np.mean(linear)), float(np.mean(angular))


def main() -> None:
    worst = 0.0
    with tempfile.TemporaryDirectory() as folder:
        for preset in PRESETS:
            bag = Path(folder) / preset
            run_simulate(SimulateRequest(out=bag, preset=preset))
            lin, ang = mean_nees(bag)
            worst = max(worst, lin, ang)
            print(f"{preset}: mean NEES linear {lin:.2f}, angular {ang:.2f} (3 expected)")
    print(f"vo_twist_nees_max {worst:.2f} nees")


if __name__ == "__main__":
    main()
