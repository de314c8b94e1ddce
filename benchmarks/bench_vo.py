"""Milliseconds per frame of the RGB-D visual odometry at 640x480 on one core.

Input: the 300 real frames of the TUM RGB-D freiburg1_rpy development set in ../shared/data
(decoded once, outside the timing). Work timed per frame: the whole ``FrameToMapTracker.track``
(GFTT + BRIEF, guided matching, RANSAC PnP, refinement with the motion prior, keyframes with local
bundle adjustment) with the published calibration (intrinsics + distortion) and the Kinect's
published depth noise, once with the other options at their defaults and once with the
rolling-shutter readout estimated online (one more unrolling and refinement per frame).
fr1_rpy is a hard case for speed: it turns so fast that about half the frames become keyframes
and run a bundle adjustment. Baseline in the same run: GFTT detection + BRIEF description alone
on the same frames (the floor no tracker can go under). OpenCV runs on one thread; each
configuration is repeated and the median of the per-run medians is reported.

Last line: ``vo_ms_per_frame <median of the default options> ms``.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from vinenav.io import tum_rgbd
from vinenav.odometry.visual.camera import PinholeCamera
from vinenav.odometry.visual.features import FeatureExtractor
from vinenav.odometry.visual.inputs import RgbdFrame, depth_m_from_image, gray_from_image
from vinenav.odometry.visual.options import VoOptions
from vinenav.odometry.visual.tracker import FrameToMapTracker

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
FOLDER = DATA / "tum_fr1_rpy_dev"
# The published freiburg1 colour calibration (../shared/data/README.md).
CAMERA = PinholeCamera(517.3, 516.5, 318.6, 255.3, (0.2624, -0.9531, -0.0054, 0.0026, 1.1633))
KINECT_DEPTH_NOISE = 0.0019  # sigma = k z^2 (Nguyen et al. 2012)
OPTIONS = VoOptions(depth_noise_per_m2=KINECT_DEPTH_NOISE)
ESTIMATED_READOUT = VoOptions(depth_noise_per_m2=KINECT_DEPTH_NOISE, estimate_readout=True)
REPEATS = 3


def load_frames(folder: Path = FOLDER) -> list[RgbdFrame]:
    """Every frame of a TUM RGB-D folder with a depth image, decoded."""
    frames = []
    for entry in tum_rgbd.read_folder(folder):
        depth = tum_rgbd.read_depth(entry)
        if depth is None:
            continue
        rgb = tum_rgbd.read_rgb(entry)
        frames.append(RgbdFrame(rgb.stamp_s, gray_from_image(rgb), depth_m_from_image(depth)))
    return frames


def track_times(
    frames: list[RgbdFrame], options: VoOptions
) -> tuple[list[float], dict[str, float]]:
    tracker = FrameToMapTracker(CAMERA, options)
    times, stages = [], {"features": [], "matching": [], "pnp": [], "ba": []}
    for frame in frames:
        start = time.perf_counter()
        result = tracker.track(frame)
        times.append((time.perf_counter() - start) * 1e3)
        for key, values in stages.items():
            values.append(result.timings_ms.get(key, 0.0))
    return times, {k: statistics.median(v) for k, v in stages.items()}


def feature_times(frames: list[RgbdFrame]) -> list[float]:
    extractor = FeatureExtractor(OPTIONS)
    times = []
    for frame in frames:
        mask = (frame.depth_m > OPTIONS.min_depth_m) & (frame.depth_m < OPTIONS.max_depth_m)
        start = time.perf_counter()
        extractor.extract(frame.gray, mask.astype(np.uint8) * 255)
        times.append((time.perf_counter() - start) * 1e3)
    return times


def main() -> None:
    cv2.setNumThreads(1)
    frames = load_frames()
    h, w = frames[0].gray.shape
    medians, p95s, base, rs_medians = [], [], [], []
    stage_medians: list[dict[str, float]] = []
    for _ in range(REPEATS):
        times, stages = track_times(frames, OPTIONS)
        medians.append(statistics.median(times))
        p95s.append(float(np.percentile(times, 95)))
        stage_medians.append(stages)
        base.append(statistics.median(feature_times(frames)))
        rs_medians.append(statistics.median(track_times(frames, ESTIMATED_READOUT)[0]))
    med = statistics.median(medians)
    p95 = statistics.median(p95s)
    floor = statistics.median(base)
    stages = {k: statistics.median(s[k] for s in stage_medians) for k in stage_medians[0]}
    print(f"{len(frames)} frames {w}x{h}, {REPEATS} runs, one OpenCV thread")
    print("per-run medians ms: " + ", ".join(f"{m:.1f}" for m in medians))
    print("median stage ms: " + ", ".join(f"{k} {v:.1f}" for k, v in stages.items()))
    print(f"baseline GFTT+BRIEF alone: median {floor:.1f} ms/frame")
    print(f"with the readout estimated online: median {statistics.median(rs_medians):.1f} ms")
    print(f"vo p95 {p95:.1f} ms/frame; median {med / floor:.2f} x the feature baseline")
    print(f"vo_ms_per_frame {med:.1f} ms")


if __name__ == "__main__":
    main()
