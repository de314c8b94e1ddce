"""The GNSS odometry's covariance against the simulator's truth: mean NEES of its RTK-fixed
positions on seeds that no constant of the front-end or of the simulator was chosen on.

The model has no tuned constant: the receiver's reported covariance (the simulator's RTK σ of 7 mm
+ 1 ppm) plus the IMU's reported orientation covariance carried through the antenna lever arm
(the simulator's antenna sits 0.2 m behind and 0.75 m above base_link, the IMU's σ is 0.5° in
roll and pitch and 2° in yaw: 7 and 6.5 mm at the antenna, as large as the receiver's own error).
The receiver's error is a Gauss-Markov process with a 30 s time constant, so over a 10-20 s run
the mean NEES is not χ²-tight: the band is loose, and it still tells the two models apart
(without the lever-arm term, the mean is 3.9-5.7 for 2 dof on seeds 21 and 22 of these presets,
2.0-2.8 with it; ``benchmarks/bench_source_nees.py``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vinenav.io.rosbag.read import read_samples
from vinenav.odometry.gnss import FixQuality, fix_quality_of
from vinenav.pipeline.frontends import GnssRequest, run_gnss
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.recording import GNSS_ODOM_TOPIC, SIM_TOPICS
from vinenav.types import NavSatFixSample, OdometrySample

DOF = 2  # x, y


def _mean_nees(bag: Path, gnss_bag: Path) -> tuple[float, int]:
    """Mean NEES (x, y) of the RTK-fixed GNSS odometry in ``gnss_bag``, and how many fixes."""
    truth = [m.sample for m in read_samples(bag, [SIM_TOPICS.ground_truth])]
    stamps = np.array([s.stamp_s for s in truth])
    fixed = {
        m.sample.stamp_s
        for m in read_samples(bag, [SIM_TOPICS.gnss])
        if isinstance(m.sample, NavSatFixSample)
        and fix_quality_of(m.sample) == FixQuality.RTK_FIXED
    }
    values = []
    for message in read_samples(gnss_bag, [GNSS_ODOM_TOPIC]):
        out = message.sample
        assert isinstance(out, OdometrySample)
        if out.stamp_s not in fixed:
            continue
        true = truth[int(np.argmin(np.abs(stamps - out.stamp_s)))]
        assert isinstance(true, OdometrySample)
        error = (out.position_xyz - true.position_xyz)[:2]
        values.append(float(error @ np.linalg.solve(out.pose_cov[:2, :2], error)))
    return float(np.mean(values)), len(values)


@pytest.mark.parametrize(("preset", "seed"), [("thesis_straight", 31), ("row_uturn_short", 32)])
def test_rtk_positions_are_as_uncertain_as_they_report(tmp_path, preset, seed):
    bag = tmp_path / "run"
    run_simulate(SimulateRequest(out=bag, preset=preset, seed=seed, camera=False))
    run_gnss(GnssRequest(bag, out_bag=tmp_path / "honest"))
    navsat_like = tmp_path / "navsat_like.yaml"
    navsat_like.write_text("lever_arm_covariance: false\n")
    run_gnss(GnssRequest(bag, params_path=navsat_like, out_bag=tmp_path / "navsat_like"))
    honest, n = _mean_nees(bag, tmp_path / "honest")
    leaving_out, _ = _mean_nees(bag, tmp_path / "navsat_like")
    assert n > 40  # 5 Hz fixes, RTK-fixed after the receiver's start-up
    assert 0.5 * DOF <= honest <= 1.75 * DOF
    assert leaving_out > 1.4 * honest  # the orientation's share is not a rounding error
