"""``vinenav groundtruth`` on bags written like the simulator's: pipeline calls and the CLI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.groundtruth.scans import THESIS_LANDMARKS, laser_pose, ray_trace, vine_trunks, world
from vinenav.errors import InputError
from vinenav.io.landmarks import LandmarkTable, landmarks_text, read_landmarks
from vinenav.io.rosbag.read import read_samples
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import read_tum
from vinenav.pipeline.groundtruth import GroundTruthMethod, GroundTruthRequest, run_groundtruth
from vinenav.types import LaserScanSample, PoseSample, StaticTransform

MOUNT_XYZ = (0.35, 0.0, 0.3)
LAYOUT = np.vstack((THESIS_LANDMARKS, [[4.5, 1.2], [10.5, 1.1]]))  # thesis line + two more


def drive(n: int = 150) -> np.ndarray:
    """6 m along the alley at 1 m/s (25 Hz), weaving gently."""
    x = np.linspace(3.0, 9.0, n)
    return np.column_stack((x, 0.1 * np.sin(x), np.arctan(0.1 * np.cos(x))))


def write_bag(
    path: Path,
    truth: np.ndarray,
    landmarks: np.ndarray = LAYOUT,
    *,
    offset_m: float = 0.02,
    intensities: bool = True,
    map_rows: np.ndarray | None = None,
    tf: bool = True,
) -> Path:
    rng = np.random.default_rng(11)
    centres, radii, inten = world(landmarks, 0.05, vine_trunks())
    with BagWriter(path) as bag:
        if tf:
            bag.write_static_transforms(
                [
                    StaticTransform(
                        "base_link", "laser", np.array(MOUNT_XYZ), np.array([0, 0, 0, 1.0])
                    )
                ]
            )
        for k, pose in enumerate(truth):
            scan = ray_trace(
                laser_pose(pose, np.array([MOUNT_XYZ[0], MOUNT_XYZ[1], 0.0])),
                centres,
                radii,
                inten,
                stamp_s=100.0 + 0.04 * k,
                rng=rng,
                sigma_m=0.012,
                offset_m=offset_m,
            )
            if not intensities:
                scan = LaserScanSample(**{**scan.__dict__, "intensities": np.zeros(0)})
            bag.write("/scan", scan)
    rows = landmarks if map_rows is None else map_rows
    ids = tuple(f"lm{k}" for k in range(len(rows)))
    table = LandmarkTable(ids, np.asarray(rows, dtype=np.float64), np.full(len(rows), 0.05))
    (path / "landmarks.csv").write_text(landmarks_text(table), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    truth = drive()
    return write_bag(tmp_path_factory.mktemp("gt") / "run", truth), truth


def position_errors(traj, truth: np.ndarray) -> np.ndarray:
    index = np.rint((traj.stamps_s - 100.0) / 0.04).astype(int)
    return np.linalg.norm(traj.positions_xyz[:, :2] - truth[index, :2], axis=1)


def test_lsq_ground_truth_from_a_bag(run_bag, tmp_path):
    bag, truth = run_bag
    request = GroundTruthRequest(
        bag, tum_path=tmp_path / "gt.tum", out_bag=tmp_path / "gt_bag", initial_pose=(3.0, 0.0, 0.0)
    )
    outcome = run_groundtruth(request)
    assert outcome.map_source.endswith("landmarks.csv")
    assert outcome.scans == len(truth)
    assert len(outcome.trajectory) == outcome.status_counts["ok"] >= 0.9 * len(truth)
    errors = position_errors(outcome.trajectory, truth)
    assert np.sqrt(np.mean(errors**2)) < 0.015  # 12 mm noise, a 20 mm offset removed
    assert any("range offset +" in note for note in outcome.notes)
    assert outcome.map_fit is not None and not outcome.map_fit.problems
    # Below 1: the model keeps a per-landmark systematic error (σ_b) that this bag, whose only
    # systematic error is the common offset (removed), does not have.
    assert 0.1 < outcome.map_fit.median_normalised_chi2 < 1.0
    tum = read_tum(tmp_path / "gt.tum")
    np.testing.assert_allclose(tum.positions_xyz, outcome.trajectory.positions_xyz)
    poses = [m.sample for m in read_samples(tmp_path / "gt_bag", ["/groundtruth/pose"])]
    assert len(poses) == len(tum) and isinstance(poses[0], PoseSample)
    assert poses[0].frame_id == "map"
    cov = poses[0].pose_cov
    assert 0.0 < cov[0, 0] < 1e-3 and 0.0 < cov[5, 5] < 1e-3 and cov[2, 2] == 1e6


def test_thesis_method_from_the_same_bag_is_worse(run_bag, tmp_path):
    bag, truth = run_bag
    lsq = run_groundtruth(GroundTruthRequest(bag, initial_pose=(3.0, 0.0, 0.0)))
    thesis = run_groundtruth(
        GroundTruthRequest(bag, method=GroundTruthMethod.THESIS, initial_pose=(3.0, 0.0, 0.0))
    )
    assert thesis.trajectory.name == "thesis" and thesis.trajectory.frame_id == "map"
    assert sum("thesis assumption" in note for note in thesis.notes) >= 5
    rmse = [np.sqrt(np.mean(position_errors(o.trajectory, truth) ** 2)) for o in (lsq, thesis)]
    assert rmse[1] > 3.0 * rmse[0]


def test_on_the_fly_map_is_written_beside_the_poses(tmp_path):
    truth = drive(100)
    bag = write_bag(tmp_path / "run", truth)
    (bag / "landmarks.csv").unlink()
    outcome = run_groundtruth(GroundTruthRequest(bag, out_bag=tmp_path / "out"))
    assert outcome.map_source.startswith("mapped on the fly")
    assert len(outcome.trajectory) > 50
    mapped = read_landmarks(tmp_path / "out" / "landmarks.csv")
    assert len(mapped) >= 3


def test_scans_without_intensities_are_refused(tmp_path):
    bag = write_bag(tmp_path / "run", drive(5), intensities=False)
    with pytest.raises(InputError, match="intensities") as info:
        run_groundtruth(GroundTruthRequest(bag))
    assert info.value.field == "/scan" and info.value.path == str(bag)


def test_no_landmark_ever_seen_is_refused(tmp_path):
    bag = write_bag(tmp_path / "run", drive(5))
    with pytest.raises(InputError, match=r"no reflector in 5 scans.*highest seen 3000"):
        run_groundtruth(GroundTruthRequest(bag, intensity_threshold=5000.0))


def test_map_in_millimetres_is_detected(tmp_path):
    bag = write_bag(tmp_path / "run", drive(20), map_rows=LAYOUT * 1000.0)
    with pytest.raises(InputError, match="millimetres"):
        run_groundtruth(GroundTruthRequest(bag))


def test_map_of_another_place_is_reported_by_its_residuals(tmp_path):
    # Right units, but two landmarks misplaced by 15 cm: poses still come (the gate drops them),
    # and the two are named.
    wrong = LAYOUT.copy()
    wrong[1] += [0.15, 0.0]
    wrong[3] += [0.0, -0.15]
    bag = write_bag(tmp_path / "run", drive(60), map_rows=wrong)
    outcome = run_groundtruth(GroundTruthRequest(bag, initial_pose=(3.0, 0.0, 0.0)))
    assert outcome.map_fit is not None and outcome.rejected_associations > 0
    reported = " ".join(outcome.map_fit.problems)
    assert "landmark lm1 was rejected" in reported and "landmark lm3 was rejected" in reported
    assert "lm0" not in reported and "lm2" not in reported


def test_missing_scanner_mount_is_named(tmp_path):
    bag = write_bag(tmp_path / "run", drive(5), tf=False)
    with pytest.raises(InputError, match="no static transform chain from 'base_link'"):
        run_groundtruth(GroundTruthRequest(bag))


def vinenav(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vinenav", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def test_cli_prints_the_summary_and_writes_tum(run_bag, tmp_path):
    bag, truth = run_bag
    out = tmp_path / "gt.tum"
    proc = vinenav("groundtruth", bag, "--tum", out, "--initial-pose", "3", "0", "0")
    assert proc.returncode == 0, proc.stderr
    for text in ("scans with reflectors", "gaps", "landmark lm0", "median χ²/dof"):
        assert text in proc.stdout
    errors = position_errors(read_tum(out), truth)
    assert np.sqrt(np.mean(errors**2)) < 0.015


def test_cli_bad_input_is_one_line_and_exit_2(tmp_path):
    bag = write_bag(tmp_path / "run", drive(3), intensities=False)
    proc = vinenav("groundtruth", bag)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "intensities" in proc.stderr
    proc = vinenav("groundtruth", bag, "--method", "magic")
    assert proc.returncode == 2 and "unknown method" in proc.stderr
