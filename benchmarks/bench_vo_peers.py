"""vinenav's visual odometry beside OpenCV's frame-to-frame RGB-D odometry, same frames, one run.

Data: the 300 real frames of the TUM RGB-D freiburg1_rpy development set in ../shared/data
(decoded once, outside the timing), scored against its motion-capture truth. Both methods get
only what a user knows: the published colour calibration (intrinsics + distortion) and, for
vinenav, the Kinect's published depth noise. OpenCV's odometry has no distortion model, so its
colour and depth images are undistorted first (bilinear / nearest remap, outside the timing)
and it gets the same intrinsics; it runs ``cv2.Odometry`` (OpenCV 5.x; ``cv2.rgbd`` in 4.x),
RGB_DEPTH, COMMON, default settings, each frame prepared once and registered to the previous.
vinenav runs twice: with its defaults (global shutter) and with the rolling-shutter readout
estimated online ("vinenav rs").

Scored: ATE (RMSE after SE(3) alignment), RPE over 1 frame (RMSE of the translation) and the
path length over the true one, on the frames the VO's constants were tuned on (0-149), on the
held-out frames (150-299, aligned on their own) and on the whole set; median milliseconds per
frame of the whole per-frame work on one OpenCV thread, and the ratios vinenav / OpenCV.

Last line: ``vo_ate_over_opencv_rgbd <ATE ratio on the whole set> x``.
"""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.bench_vo import CAMERA, ESTIMATED_READOUT, FOLDER, OPTIONS, load_frames

from vinenav.evaluation.evaluate import EvaluationOptions, evaluate
from vinenav.io.trajectories import read_tum
from vinenav.odometry.visual.inputs import RgbdFrame
from vinenav.odometry.visual.options import VoOptions
from vinenav.odometry.visual.tracker import FrameToMapTracker
from vinenav.types import Trajectory

PARTS = {"tuned 0-149": (0, 150), "held-out 150-299": (150, 300), "whole 0-299": (0, 300)}


@dataclass(frozen=True)
class Scores:
    """ATE and RPE(1 frame) RMSE (m) and estimated / true path length."""

    ate_m: float
    rpe_m: float
    length_ratio: float


def score(truth: Trajectory, est: Trajectory) -> Scores:
    """Scores of ``est`` against ``truth`` (SE(3) alignment)."""
    result = evaluate(truth, est, EvaluationOptions(re_lengths_m=()))
    rpe = result.rpe["1"].trans_m
    return Scores(
        float(np.sqrt(np.mean(result.ate.trans_m**2))),
        float(np.sqrt(np.mean(rpe**2))),
        result.est.length_m / result.ref.length_m,
    )


def vinenav_run(
    frames: list[RgbdFrame], options: VoOptions = OPTIONS
) -> tuple[NDArray[np.float64], list[float]]:
    """Camera poses (N, 4, 4) and milliseconds per frame."""
    tracker = FrameToMapTracker(CAMERA, options)
    poses, times = [], []
    for frame in frames:
        start = time.perf_counter()
        poses.append(tracker.track(frame).T_odom_cam)
        times.append((time.perf_counter() - start) * 1e3)
    return np.stack(poses), times


def opencv_run(frames: list[RgbdFrame]) -> tuple[NDArray[np.float64], list[float]]:
    """Camera poses (N, 4, 4) and milliseconds per frame of OpenCV's RGB-D odometry."""
    h, w = frames[0].gray.shape
    K = CAMERA.K
    map_x, map_y = cv2.initUndistortRectifyMap(K, CAMERA.dist_coeffs, None, K, (w, h), cv2.CV_32FC1)
    settings = cv2.OdometrySettings()
    settings.setCameraMatrix(K.astype(np.float32))
    odometry = cv2.Odometry(cv2.OdometryType_RGB_DEPTH, settings, cv2.OdometryAlgoType_COMMON)
    pose = np.eye(4)
    poses, times = [pose], []
    previous = None
    for frame in frames:
        gray = cv2.remap(frame.gray, map_x, map_y, cv2.INTER_LINEAR)
        depth = cv2.remap(frame.depth_m, map_x, map_y, cv2.INTER_NEAREST)
        start = time.perf_counter()
        current = cv2.OdometryFrame(depth, gray)
        odometry.prepareFrame(current)
        if previous is not None:
            ok, Rt = odometry.compute(previous, current)
            # Rt maps points of the previous camera into the current one.
            step = np.linalg.inv(Rt) if ok else np.eye(4)
            pose = pose @ step
            poses.append(pose)
        times.append((time.perf_counter() - start) * 1e3)
        previous = current
    return np.stack(poses), times[1:]


def main() -> None:
    cv2.setNumThreads(1)
    frames = load_frames()
    truth = read_tum(FOLDER / "groundtruth.txt")
    stamps = np.array([f.stamp_s for f in frames])
    runs = {
        "vinenav": vinenav_run(frames),
        "vinenav rs": vinenav_run(frames, ESTIMATED_READOUT),
        "opencv rgbd": opencv_run(frames),
    }
    scores: dict[str, dict[str, Scores]] = {}
    for name, (poses, _times) in runs.items():
        scores[name] = {}
        for part, (a, b) in PARTS.items():
            est = Trajectory.from_poses(stamps[a:b], poses[a:b], name=name)
            scores[name][part] = score(truth, est)
    ms = {name: statistics.median(times) for name, (_poses, times) in runs.items()}
    print(f"{len(frames)} frames of {FOLDER.name}, one OpenCV thread, OpenCV {cv2.__version__}")
    print(f"{'method':<12} {'part':<17} {'ATE m':>8} {'RPE1 m':>8} {'length':>7}")
    for name, by_part in scores.items():
        for part, s in by_part.items():
            print(f"{name:<12} {part:<17} {s.ate_m:8.4f} {s.rpe_m:8.4f} {s.length_ratio:7.2f}")
    for name, value in ms.items():
        print(f"{name}: median {value:.1f} ms/frame")
    ours, peer = scores["vinenav"], scores["opencv rgbd"]
    for part in PARTS:
        print(
            f"vinenav / opencv, {part}: ATE {ours[part].ate_m / peer[part].ate_m:.2f}, "
            f"RPE {ours[part].rpe_m / peer[part].rpe_m:.2f}"
        )
    print(f"vinenav / opencv time: {ms['vinenav'] / ms['opencv rgbd']:.2f}")
    whole = "whole 0-299"
    print(f"vo_ate_over_opencv_rgbd {ours[whole].ate_m / peer[whole].ate_m:.2f} x")


if __name__ == "__main__":
    main()
