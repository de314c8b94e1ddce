"""Real data: TUM RGB-D freiburg1_rpy, first 60 frames (≈2 s of fast hand-held rotation),
against its motion-capture ground truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vinenav.evaluation.evaluate import EvaluationOptions, evaluate
from vinenav.io.trajectories import read_tum
from vinenav.odometry.visual.options import VoOptions
from vinenav.pipeline.vo import VoOutcome, VoRequest, run_vo

# The calibrated freiburg1 colour camera (README of ../shared/data).
FR1_CAMERA = (517.3, 516.5, 318.6, 255.3)
FR1_DISTORTION = (0.2624, -0.9531, -0.0054, 0.0026, 1.1633)
# The Kinect's colour camera has a rolling shutter; its readout, as a fraction of the 1/30 s
# frame interval, is not published. 0.4 was picked on this sequence in an earlier sweep, so the
# second test checks the whole plausible range rather than that one value.
KINECT_READOUT = 0.4
# The Kinect v1's depth noise, sigma = 0.0012 + 0.0019 (z - 0.4)^2 m (Nguyen et al., 3DIMPVT 2012).
KINECT_DEPTH_NOISE = 0.0019
READOUT_RANGE = (0.3, 0.4, 0.5, 0.6, 0.7)


def _run(folder: Path, tmp_path: Path, readout: float) -> tuple[float, VoOutcome]:
    """ATE RMSE (m, SE(3) alignment) of the VO with a rolling-shutter readout, and the run."""
    tum = tmp_path / f"vo_{readout}.tum"
    request = VoRequest(
        folder,
        options=VoOptions(rolling_shutter_readout=readout, depth_noise_per_m2=KINECT_DEPTH_NOISE),
        camera=FR1_CAMERA,
        distortion=FR1_DISTORTION,
        tum_path=tum,
    )
    outcome = run_vo(request)
    ref = read_tum(folder / "groundtruth.txt")
    result = evaluate(ref, read_tum(tum), EvaluationOptions(re_lengths_m=()))
    assert len(result.ref) == 60
    return float(np.sqrt(np.mean(result.ate.trans_m**2))), outcome


def test_fr1_rpy_ate_within_two_centimetres(shared_data, tmp_path):
    ate, outcome = _run(shared_data / "tum_fr1_rpy_head", tmp_path, KINECT_READOUT)
    assert outcome.stats.frames == 60 and outcome.stats.lost == 0
    assert ate <= 0.02
    assert outcome.stats.inliers["min"] >= 20


def test_rolling_shutter_correction_helps_over_its_plausible_range(shared_data, tmp_path):
    folder = shared_data / "tum_fr1_rpy_head"
    ates = [_run(folder, tmp_path, readout)[0] for readout in READOUT_RANGE]
    global_shutter, _ = _run(folder, tmp_path, 0.0)
    assert float(np.median(ates)) <= 0.02
    assert max(ates) <= 0.03
    # Modelled as a global shutter, the fast rotation of this sequence costs accuracy.
    assert global_shutter > 1.4 * float(np.median(ates))
