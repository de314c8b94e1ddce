"""The sources' covariances against the simulator's truth, on seeds that no constant of the
front-ends or of the simulator was chosen on: mean NEES of the GNSS odometry's RTK-fixed positions,
of the IMU's orientation, which the filters fuse with the covariance it reports, and of the wheel
odometry's forward speed.

The model has no tuned constant: the receiver's reported covariance (the simulator's RTK σ of 7 mm
+ 1 ppm) plus the IMU's reported orientation covariance carried through the antenna lever arm
(the simulator's antenna sits 0.2 m behind and 0.75 m above base_link, the IMU's σ is 0.5° in
roll and pitch and 2° in yaw: 7 and 6.5 mm at the antenna, as large as the receiver's own error).
The receiver's error is a Gauss-Markov process with a 30 s time constant, so over a 10-20 s run
the mean NEES is not χ²-tight: the band is loose, and it still tells the two models apart
(without the lever-arm term, the mean is 3.9-5.7 for 2 dof on seeds 21 and 22 of these presets,
1.9-2.6 with it; ``benchmarks/bench_source_nees.py``). The IMU's orientation error is white
noise plus a bias drawn per seed within its reported σ (3.2-4.1 for 3 dof on seeds 21 and 22).
The wheel speed's σ (5 % of the speed plus 1 cm/s, a real Husky's) is up to 1.5x timid on these
runs (NEES 0.46-1.02 for 1 dof), hence the band's lower end of 1/3. Not tested: the wheel yaw
rate, whose σ (0.03 rad/s, a real skid-steer's slip) is far larger than the simulated Husky's
error (mean NEES 0.00-0.27 for 1 dof: timid, README).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vinenav.evaluation.association import nearest_indices
from vinenav.io.rosbag.read import read_samples
from vinenav.odometry.gnss import FixQuality, fix_quality_of
from vinenav.pipeline.frontends import GnssRequest, WheelOdomRequest, run_gnss, run_wheel_odometry
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.recording import GNSS_ODOM_TOPIC, SIM_TOPICS, WHEEL_ODOM_TOPIC
from vinenav.types import ImuSample, NavSatFixSample, OdometrySample

GNSS_DOF = 2  # x, y
IMU_DOF = 3  # roll, pitch, yaw


class Truth:
    """The simulator's ``/ground_truth/odom`` of a recording, read once, at the nearest stamp."""

    def __init__(self, bag: Path) -> None:
        self.odom = [m.sample for m in read_samples(bag, [SIM_TOPICS.ground_truth])]
        self.stamps = np.array([s.stamp_s for s in self.odom])

    def at(self, stamps_s: list[float]) -> list[OdometrySample]:
        _, nearest = nearest_indices(np.asarray(stamps_s), self.stamps, np.inf)
        return [self.odom[i] for i in nearest]


def _samples(bag: Path, topic: str) -> list[Any]:
    return [m.sample for m in read_samples(bag, [topic])]


def _mean_nees(bag: Path, gnss_bag: Path, truth: Truth) -> tuple[float, int]:
    """Mean NEES (x, y) of the RTK-fixed GNSS odometry in ``gnss_bag``, and how many fixes."""
    fixed = {
        fix.stamp_s
        for fix in _samples(bag, SIM_TOPICS.gnss)
        if isinstance(fix, NavSatFixSample) and fix_quality_of(fix) == FixQuality.RTK_FIXED
    }
    outs = [o for o in _samples(gnss_bag, GNSS_ODOM_TOPIC) if o.stamp_s in fixed]
    values = []
    for out, true in zip(outs, truth.at([o.stamp_s for o in outs]), strict=True):
        assert isinstance(out, OdometrySample)
        error = (out.position_xyz - true.position_xyz)[:2]
        values.append(float(error @ np.linalg.solve(out.pose_cov[:2, :2], error)))
    return float(np.mean(values)), len(values)


def _imu_mean_nees(bag: Path, truth: Truth) -> float:
    """Mean NEES of the IMU orientation (the rotation vector of ``R_trueᵀ R_imu``, rad)."""
    imus = _samples(bag, SIM_TOPICS.imu)
    values = []
    for imu, true in zip(imus, truth.at([i.stamp_s for i in imus]), strict=True):
        assert isinstance(imu, ImuSample)
        error = Rotation.from_quat(true.quat_xyzw).inv() * Rotation.from_quat(imu.quat_xyzw)
        e = error.as_rotvec()
        values.append(float(e @ np.linalg.solve(imu.orientation_cov, e)))
    return float(np.mean(values))


def _wheel_speed_mean_nees(wheel_bag: Path, truth: Truth) -> float:
    """Mean NEES (1 dof) of the wheel odometry's forward speed, m/s, against the true one."""
    outs = _samples(wheel_bag, WHEEL_ODOM_TOPIC)
    values = []
    for out, true in zip(outs, truth.at([o.stamp_s for o in outs]), strict=True):
        assert isinstance(out, OdometrySample)
        error = out.linear_velocity[0] - true.linear_velocity[0]
        values.append(float(error**2 / out.twist_cov[0, 0]))
    return float(np.mean(values))


@pytest.mark.parametrize(("preset", "seed"), [("thesis_straight", 31), ("row_uturn_short", 32)])
def test_sources_are_as_uncertain_as_they_report(tmp_path, preset, seed):
    bag = tmp_path / "run"
    run_simulate(SimulateRequest(out=bag, preset=preset, seed=seed, camera=False))
    run_gnss(GnssRequest(bag, out_bag=tmp_path / "honest"))
    navsat_like = tmp_path / "navsat_like.yaml"
    navsat_like.write_text("lever_arm_covariance: false\n")
    run_gnss(GnssRequest(bag, params_path=navsat_like, out_bag=tmp_path / "navsat_like"))
    truth = Truth(bag)
    honest, n = _mean_nees(bag, tmp_path / "honest", truth)
    leaving_out, _ = _mean_nees(bag, tmp_path / "navsat_like", truth)
    assert n > 40  # 5 Hz fixes, RTK-fixed after the receiver's start-up
    assert 0.5 * GNSS_DOF <= honest <= 1.75 * GNSS_DOF  # measured 2.32, 1.48 (4.98, 3.22 without)
    assert leaving_out > 1.4 * honest  # the orientation's share is not a rounding error
    assert 0.5 * IMU_DOF <= _imu_mean_nees(bag, truth) <= 1.75 * IMU_DOF  # measured 4.38, 2.78
    run_wheel_odometry(WheelOdomRequest(bag, out_bag=tmp_path / "wheel"))
    wheel = _wheel_speed_mean_nees(tmp_path / "wheel", truth)
    assert 1.0 / 3.0 <= wheel <= 1.75  # 1 dof; measured 0.81, 0.60 (0.46 straight, 1.02 turning)
