"""``vinenav vo`` end to end on a recorded corridor bag: base_link output through the mount,
odometry with covariance in the output bag, and defined behaviour on bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from tests.odometry.visual.scene import CAMERA, HEIGHT, WIDTH, Corridor, drive_poses, texture
from vinenav.cli import app
from vinenav.io.rosbag.read import read_samples
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import read_tum
from vinenav.pipeline.vo import VoRequest, run_vo
from vinenav.types import CameraInfoSample, ImageSample, OdometrySample, StaticTransform

N = 24
COLOUR, DEPTH, INFO = (
    "/camera/color/image_raw",
    "/camera/aligned_depth_to_color/image_raw",
    "/camera/color/camera_info",
)
OPTICAL = "camera_color_optical_frame"
# Optical frame in base_link (REP-103): z_opt = x_base, x_opt = -y_base, y_opt = -z_base.
R_BASE_OPT = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
CAMERA_LINK_XYZ = np.array([0.35, 0.0, 0.6])


def _mount() -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R_BASE_OPT, CAMERA_LINK_XYZ
    return T


def _write_bag(path, *, info: bool = True, spoil: bool = False) -> np.ndarray:
    """A corridor recording; returns the true base_link poses in the odom frame (N, 4, 4)."""
    stamps, poses = drive_poses(N)
    scene = Corridor(texture())
    k = np.array([[CAMERA.fx, 0, CAMERA.cx], [0, CAMERA.fy, CAMERA.cy], [0, 0, 1.0]])
    quat_opt = Rotation.from_matrix(R_BASE_OPT).as_quat()
    with BagWriter(path) as bag:
        bag.write_static_transforms([
            StaticTransform("base_link", "camera_link", CAMERA_LINK_XYZ, np.array([0, 0, 0, 1.0])),
            StaticTransform("camera_link", OPTICAL, np.zeros(3), quat_opt),
        ])  # fmt: skip
        for i, (pose, stamp) in enumerate(zip(poses, stamps, strict=True)):
            frame = scene.render(pose, float(stamp))
            rgb = np.repeat(frame.gray[:, :, None], 3, axis=2)
            depth_mm = np.round(frame.depth_m * 1000.0).astype(np.uint16)
            if info:
                bag.write(INFO, CameraInfoSample(stamp, OPTICAL, WIDTH, HEIGHT, k, np.zeros(5)))
            bag.write(COLOUR, ImageSample(stamp, OPTICAL, "rgb8", rgb))
            if spoil and i == 5:
                continue  # colour without depth
            if spoil and i == 8:
                depth_mm = depth_mm[:-2]  # wrong size
            bag.write(DEPTH, ImageSample(stamp + 0.001, OPTICAL, "16UC1", depth_mm))
            if spoil and i == 11:
                bag.write(COLOUR, ImageSample(stamp, OPTICAL, "rgb8", rgb))  # duplicate stamp
    T = _mount()
    rel = np.linalg.inv(poses[0]) @ poses
    return T @ rel @ np.linalg.inv(T)


@pytest.fixture(scope="module")
def corridor_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("vo") / "corridor"
    truth = _write_bag(path)
    return path, truth


def test_bag_odometry_is_base_link_motion_through_the_mount(corridor_bag, tmp_path):
    bag, truth = corridor_bag
    outcome = run_vo(VoRequest(bag, out_bag=tmp_path / "out", tum_path=tmp_path / "vo.tum"))
    np.testing.assert_allclose(outcome.T_base_cam, _mount(), atol=1e-12)
    est = outcome.trajectory.positions_xyz
    # ≈ 2.5 % of the 0.92 m drive: camera rotation errors grow through the 0.7 m lever arm.
    assert np.linalg.norm(est - truth[:, :3, 3], axis=1).max() < 0.035
    assert truth[-1, 0, 3] > 0.8  # base_link drove forward along its x axis
    assert outcome.stats.lost == 0 and outcome.stats.frames == N
    odo = [m.sample for m in read_samples(tmp_path / "out", ["/odometry/vo"])]
    assert len(odo) == N and all(isinstance(s, OdometrySample) for s in odo)
    assert odo[3].frame_id == "odom" and odo[3].child_frame_id == "base_link"
    assert 0.0 < odo[3].pose_cov[0, 0] < 1e-2
    speed = np.linalg.norm(np.stack([s.linear_velocity for s in odo[2:]]), axis=1)
    assert np.median(speed) == pytest.approx(0.6, rel=0.15)  # the drive's 0.6 m/s
    tum = read_tum(tmp_path / "vo.tum")
    np.testing.assert_allclose(tum.positions_xyz, est, atol=1e-9)


def test_cli_needs_camera_info_or_camera(tmp_path):
    bag = tmp_path / "no_info"
    _write_bag(bag, info=False)
    runner = CliRunner()
    result = runner.invoke(app, ["vo", str(bag)])
    assert result.exit_code == 2
    assert "--camera" in result.output and INFO in result.output
    camera = [str(v) for v in (CAMERA.fx, CAMERA.fy, CAMERA.cx, CAMERA.cy)]
    out = tmp_path / "vo.tum"
    result = runner.invoke(app, ["vo", str(bag), "--camera", *camera, "--tum", str(out)])
    assert result.exit_code == 0, result.output
    assert len(read_tum(out)) == N


def test_bad_input_is_counted_in_the_stats(tmp_path):
    bag = tmp_path / "spoilt"
    _write_bag(bag, spoil=True)
    result = CliRunner().invoke(app, ["vo", str(bag), "--stats", "--features", "gftt-brief"])
    assert result.exit_code == 0, result.output
    assert "'missing_depth': 1" in result.output
    assert "'size_mismatch': 1" in result.output
    assert "'duplicate_stamp': 1" in result.output
    assert "p95" in result.output and "inliers:" in result.output
    outcome = run_vo(VoRequest(bag))
    assert outcome.stats.frames == N - 2 and outcome.stats.lost == 0


def test_unknown_feature_type_and_missing_input(tmp_path):
    runner = CliRunner()
    result = runner.invoke(app, ["vo", str(tmp_path), "--features", "surf"])
    assert result.exit_code == 2 and "unknown feature type 'surf'" in result.output
    result = runner.invoke(app, ["vo", str(tmp_path / "absent")])
    assert result.exit_code == 2 and "no such bag" in result.output
