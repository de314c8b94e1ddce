"""Acceptance on the simulator's thesis run (22.5 s, 9 m at 0.4 m/s past three posts on a line):
the LiDAR ground truth against the simulator's true pose ``/ground_truth/odom``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vinenav.io.rosbag.poses import read_pose_topic
from vinenav.io.rosbag.read import read_samples
from vinenav.pipeline.groundtruth import GroundTruthMethod, GroundTruthRequest, run_groundtruth
from vinenav.types import Trajectory


@pytest.fixture(scope="module")
def thesis_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "thesis"
    proc = subprocess.run(
        [sys.executable, "-m", "vinenav", "simulate", "--preset", "thesis_straight",
         "--no-camera", "--out", str(out)],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return out


def errors_against_truth(traj: Trajectory, bag: Path) -> tuple[np.ndarray, np.ndarray]:
    """Planar position errors (m) and yaw errors (rad) at the trajectory's stamps."""
    truth = read_pose_topic(bag, "/ground_truth/odom")
    index = np.clip(np.searchsorted(truth.stamps_s, traj.stamps_s), 0, len(truth) - 1)
    assert np.abs(truth.stamps_s[index] - traj.stamps_s).max() < 1e-6  # 100 Hz truth, 25 Hz scans
    position = np.linalg.norm(traj.positions_xyz[:, :2] - truth.positions_xyz[index, :2], axis=1)
    yaw = Rotation.from_quat(traj.quats_xyzw).as_euler("ZYX")[:, 0]
    true_yaw = Rotation.from_quat(truth.quats_xyzw[index]).as_euler("ZYX")[:, 0]
    return position, (yaw - true_yaw + np.pi) % (2 * np.pi) - np.pi


def test_least_squares_ground_truth_is_within_3_cm(thesis_run, tmp_path):
    outcome = run_groundtruth(GroundTruthRequest(thesis_run, out_bag=tmp_path / "gt"))
    # Every scan that sees two posts or more gets a pose; the others see one (the last post,
    # once the first two are behind the 270° field of view) and are gaps.
    assert outcome.status_counts["ok"] == len(outcome.trajectory) > 350
    assert set(outcome.status_counts) == {"ok", "too_few_landmarks"}
    position, yaw = errors_against_truth(outcome.trajectory, thesis_run)
    rmse = float(np.sqrt(np.mean(position**2)))
    print(f"lsq: {len(position)} poses, position RMSE {rmse:.4f} m, max {position.max():.4f} m, "
          f"yaw RMSE {np.degrees(np.sqrt(np.mean(yaw**2))):.3f} deg")  # fmt: skip
    assert rmse <= 0.03
    assert rmse < 0.015  # measured 8.3 mm
    # The per-pose covariances against the errors (NEES of x, y, yaw; χ²(3) has mean 3).
    poses = [m.sample for m in read_samples(tmp_path / "gt", ["/groundtruth/pose"])]
    truth = read_pose_topic(thesis_run, "/ground_truth/odom")
    index = np.searchsorted(truth.stamps_s, [p.stamp_s for p in poses])
    nees = []
    for pose, pos_err_index, yaw_err in zip(poses, index, yaw, strict=True):
        err = np.append(pose.position_xyz[:2] - truth.positions_xyz[pos_err_index, :2], yaw_err)
        cov = pose.pose_cov[np.ix_([0, 1, 5], [0, 1, 5])]
        nees.append(err @ np.linalg.solve(cov, err))
    # Measured: mean 1.39 over 408 poses, i.e. the covariance is about twice the error's spread
    # (conservative; a consistent one would give 3). Both sides are held: never overconfident,
    # and no more pessimistic than it is now (a covariance blown up 3x more would fail).
    assert 1.0 < np.mean(nees) < 3.5


def test_thesis_method_error_beside_it(thesis_run):
    lsq = run_groundtruth(GroundTruthRequest(thesis_run))
    thesis = run_groundtruth(GroundTruthRequest(thesis_run, method=GroundTruthMethod.THESIS))
    lsq_err, _ = errors_against_truth(lsq.trajectory, thesis_run)
    thesis_err, _ = errors_against_truth(thesis.trajectory, thesis_run)
    lsq_rmse = float(np.sqrt(np.mean(lsq_err**2)))
    thesis_rmse = float(np.sqrt(np.mean(thesis_err**2)))
    print(f"thesis method: {len(thesis_err)} positions, RMSE {thesis_rmse:.4f} m "
          f"(max {thesis_err.max():.4f} m) vs least squares {lsq_rmse:.4f} m")  # fmt: skip
    assert len(thesis.trajectory) > len(lsq.trajectory)  # it also runs where one post is seen
    assert thesis_rmse > 5.0 * lsq_rmse  # measured 0.16 m vs 0.008 m


def test_smoothing_with_the_wheel_odometry_halves_the_error(thesis_run):
    raw = run_groundtruth(GroundTruthRequest(thesis_run))
    smoothed = run_groundtruth(GroundTruthRequest(thesis_run, smooth=True))
    assert np.array_equal(smoothed.trajectory.stamps_s, raw.trajectory.stamps_s)  # no new poses
    raw_err, _ = errors_against_truth(raw.trajectory, thesis_run)
    smooth_err, _ = errors_against_truth(smoothed.trajectory, thesis_run)
    rmse = [float(np.sqrt(np.mean(e**2))) for e in (raw_err, smooth_err)]
    print(f"smoothing with the wheel odometry: RMSE {rmse[0]:.4f} -> {rmse[1]:.4f} m")
    assert rmse[1] < 0.75 * rmse[0]  # measured 8.3 -> 4.6 mm
