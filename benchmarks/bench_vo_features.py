"""Every feature type of the visual odometry on accuracy and speed, as one table.

Data: the 300 real frames of the TUM RGB-D freiburg1_rpy development set in ../shared/data (fast
hand-held rotation, motion-capture truth; the published calibration and the Kinect's published
depth noise) and a simulated row U-turn (preset ``row_uturn_short``: two 6 m
passes joined by a headland turn, recorded by ``vinenav simulate`` into a temporary folder; the
simulator's true pose as reference).
Measured per feature type: ATE (RMSE after SE(3) alignment) on TUM; RMS of the relative error
over 1 m sub-trajectories and the end-point drift (% of the distance) on the simulated run;
median milliseconds per frame of ``FrameToMapTracker.track`` on one OpenCV thread on both; lost
frames. The default ``gftt-brief`` is the baseline the others are read against.

Last line: ``vo_gftt_brief_sim_ms_per_frame <median> ms``.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.bench_vo import CAMERA, FOLDER, KINECT_DEPTH_NOISE, load_frames

from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.evaluate import EvaluationOptions, evaluate
from vinenav.io.rosbag.poses import read_pose_topic
from vinenav.io.trajectories import read_tum
from vinenav.odometry.visual.inputs import RgbdFrame
from vinenav.odometry.visual.options import FeatureType, VoOptions
from vinenav.odometry.visual.tracker import FrameToMapTracker, TrackStatus
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.pipeline.vo import VoRequest, run_vo
from vinenav.types import Trajectory

TUM_TRUTH = FOLDER / "groundtruth.txt"


def tum_row(frames: list[RgbdFrame], kind: FeatureType) -> tuple[float, float, int]:
    """ATE (m), median ms per frame and lost frames on the TUM frames."""
    options = VoOptions(features=kind, depth_noise_per_m2=KINECT_DEPTH_NOISE)
    tracker = FrameToMapTracker(CAMERA, options)
    times, results = [], []
    for frame in frames:
        start = time.perf_counter()
        results.append(tracker.track(frame))
        times.append((time.perf_counter() - start) * 1e3)
    est = Trajectory.from_poses(
        np.array([r.stamp_s for r in results]), np.stack([r.T_odom_cam for r in results])
    )
    result = evaluate(read_tum(TUM_TRUTH), est, EvaluationOptions(re_lengths_m=()))
    lost = sum(r.status is TrackStatus.LOST for r in results)
    return float(np.sqrt(np.mean(result.ate.trans_m**2))), statistics.median(times), lost


def sim_row(bag: Path, kind: FeatureType) -> tuple[float, float, float, int]:
    """RE(1 m) RMS (%), end drift (% of the path), median ms per frame, lost frames."""
    outcome = run_vo(VoRequest(bag, options=VoOptions(features=kind)))
    ref = read_pose_topic(bag, "/ground_truth/odom")
    re_pct = (
        evaluate(ref, outcome.trajectory, EvaluationOptions(re_lengths_m=(1.0,))).re["1"].trans_pct
    )
    anchored = evaluate(
        ref, outcome.trajectory, EvaluationOptions(align=AlignMethod.ORIGIN, re_lengths_m=())
    )
    end_pct = 100.0 * float(anchored.ate.trans_m[-1]) / anchored.ref.length_m
    return (
        float(np.sqrt(np.mean(re_pct**2))),
        end_pct,
        outcome.stats.timing_ms["total"]["p50"],
        outcome.stats.lost,
    )


def main() -> None:
    cv2.setNumThreads(1)
    frames = load_frames()
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "row_uturn_short"
        run_simulate(SimulateRequest(out=bag, preset="row_uturn_short"))
        rows = {kind: (tum_row(frames, kind), sim_row(bag, kind)) for kind in FeatureType}
    print("| features | TUM ATE m | TUM ms/frame | sim RE(1 m) % | sim end drift % "
          "| sim ms/frame | lost TUM/sim |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for kind, ((ate, tum_ms, tum_lost), (re, end, sim_ms, sim_lost)) in rows.items():
        print(
            f"| {kind.value} | {ate:.4f} | {tum_ms:.1f} | {re:.3f} | {end:.3f} | {sim_ms:.1f} "
            f"| {tum_lost}/{sim_lost} |"
        )
    print(f"vo_gftt_brief_sim_ms_per_frame {rows[FeatureType.GFTT_BRIEF][1][2]:.1f} ms")


if __name__ == "__main__":
    main()
