"""How honest each front-end's covariance is, against the simulator's truth (NEES per source).

Data: the ``thesis_straight`` (straight rows) and ``row_uturn_short`` (two passes and a U-turn)
presets, recorded camera off by ``vinenav simulate`` with seed 21 (no constant of the front-ends
or of the filter presets was chosen on it; give other seeds as arguments) into a temporary
folder, then ``vinenav wheel-odom`` and ``vinenav gnss`` with their defaults (the Husky wheel
model, navsat_transform defaults, the bag's datum), as the shipped experiments run them.

For each source, the normalised estimation error squared ``e^T C^-1 e`` of every output against
the truth (``/ground_truth/odom``, the nearest stamp), with ``C`` the covariance the source itself
reports:
- wheel odometry twist: forward speed (m/s) and yaw rate (rad/s), 1 dof each, apart while the
  robot drives straight (true |yaw rate| < 0.05 rad/s) and while it turns;
- IMU orientation (rotation vector of ``q_true^-1 q_imu``, rad; 3 dof), and yaw alone (1 dof);
- GNSS odometry position in the world frame (x, y, m; 2 dof), RTK-fixed fixes only (GGA quality 4
  as :func:`vinenav.odometry.gnss.fix_quality_of` infers it), by thirds of the run (the
  receiver's error is correlated over ~30 s; the lever arm is removed with the IMU's yaw).
A mean NEES equal to its dof means the reported covariance matches the real error; above, the
source is over-confident; below, it is timid (a filter then under-uses it).

Last line: ``source_nees_worst_ratio <largest of mean/dof and dof/mean over the sources> ratio``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from vinenav.io.rosbag.read import read_samples
from vinenav.odometry.gnss import FixQuality, fix_quality_of
from vinenav.pipeline.frontends import GnssRequest, WheelOdomRequest, run_gnss, run_wheel_odometry
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.recording import GNSS_ODOM_TOPIC, SIM_TOPICS, WHEEL_ODOM_TOPIC
from vinenav.types import ImuSample, NavSatFixSample, OdometrySample

Array = NDArray[np.float64]
PRESETS = ("thesis_straight", "row_uturn_short")
TURNING_RAD_S = 0.05


def _samples(bag: Path, topic: str) -> list[object]:
    return [m.sample for m in read_samples(bag, [topic])]


class Truth:
    """The simulator's base pose and twist, looked up at the nearest stamp."""

    def __init__(self, bag: Path) -> None:
        self.odom = [
            s for s in _samples(bag, "/ground_truth/odom") if isinstance(s, OdometrySample)
        ]
        self.stamps = np.array([s.stamp_s for s in self.odom])

    def at(self, stamp_s: float) -> OdometrySample:
        i = int(np.clip(np.searchsorted(self.stamps, stamp_s), 1, self.stamps.size - 1))
        before, after = self.odom[i - 1], self.odom[i]
        return after if after.stamp_s - stamp_s < stamp_s - before.stamp_s else before


def _nees(error: Array, cov: Array) -> float:
    return float(error @ np.linalg.solve(cov, error))


def wheel_nees(wheel_bag: Path, truth: Truth) -> dict[str, tuple[float, float, int]]:
    """Mean NEES of the forward speed and of the yaw rate (1 dof each), and the count, driving
    straight and turning."""
    parts: dict[str, list[tuple[float, float]]] = {"straight": [], "turning": []}
    for s in _samples(wheel_bag, WHEEL_ODOM_TOPIC):
        assert isinstance(s, OdometrySample)
        g = truth.at(s.stamp_s)
        speed = (s.linear_velocity[0] - g.linear_velocity[0]) ** 2 / s.twist_cov[0, 0]
        rate = (s.angular_velocity[2] - g.angular_velocity[2]) ** 2 / s.twist_cov[5, 5]
        turning = abs(g.angular_velocity[2]) >= TURNING_RAD_S
        parts["turning" if turning else "straight"].append((float(speed), float(rate)))
    return {
        name: (_mean([v for v, _ in rows]), _mean([w for _, w in rows]), len(rows))
        for name, rows in parts.items()
    }


def imu_nees(bag: Path, truth: Truth) -> tuple[float, float]:
    """Mean NEES of the IMU orientation (3 dof) and of its yaw alone (1 dof)."""
    full, yaw = [], []
    for s in _samples(bag, SIM_TOPICS.imu):
        assert isinstance(s, ImuSample)
        g = truth.at(s.stamp_s)
        e = (Rotation.from_quat(g.quat_xyzw).inv() * Rotation.from_quat(s.quat_xyzw)).as_rotvec()
        full.append(_nees(e, s.orientation_cov))
        yaw.append(float(e[2] ** 2 / s.orientation_cov[2, 2]))
    return _mean(full), _mean(yaw)


def gnss_nees(bag: Path, gnss_bag: Path, truth: Truth) -> list[float]:
    """Mean NEES (x, y) of the RTK-fixed GNSS odometry, per third of the run."""
    fixed = set()
    for s in _samples(bag, SIM_TOPICS.gnss):
        assert isinstance(s, NavSatFixSample)
        if fix_quality_of(s) == FixQuality.RTK_FIXED:
            fixed.add(round(s.stamp_s, 6))
    values = []
    for s in _samples(gnss_bag, GNSS_ODOM_TOPIC):
        assert isinstance(s, OdometrySample)
        if round(s.stamp_s, 6) not in fixed:
            continue
        g = truth.at(s.stamp_s)
        values.append(_nees((s.position_xyz - g.position_xyz)[:2], s.pose_cov[:2, :2]))
    return [_mean(list(part)) for part in np.array_split(np.array(values), 3)]


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def main() -> None:
    seeds = [int(arg) for arg in sys.argv[1:]] or [21]
    ratios: list[float] = []

    def score(mean: float, dof: int) -> str:
        if np.isfinite(mean):
            ratios.append(max(mean / dof, dof / mean))
        return f"{mean:.2f}"

    with tempfile.TemporaryDirectory() as folder:
        for preset in PRESETS:
            for seed in seeds:
                bag = Path(folder) / f"{preset}_{seed}"
                run_simulate(SimulateRequest(out=bag, preset=preset, seed=seed, camera=False))
                wheel_bag, gnss_bag = (
                    Path(folder) / f"w{seed}{preset}",
                    Path(folder) / f"g{seed}{preset}",
                )
                run_wheel_odometry(WheelOdomRequest(bag, out_bag=wheel_bag))
                run_gnss(GnssRequest(bag, out_bag=gnss_bag))
                truth = Truth(bag)
                wheel = wheel_nees(wheel_bag, truth)
                full, yaw = imu_nees(bag, truth)
                thirds = gnss_nees(bag, gnss_bag, truth)
                wheel_text = "; ".join(
                    f"{name} ({n}) speed {score(speed, 1)}, yaw rate {score(rate, 1)}"
                    for name, (speed, rate, n) in wheel.items()
                    if n
                )
                print(
                    f"{preset} seed {seed}: wheel odometry [1 each] {wheel_text}; "
                    f"IMU orientation {score(full, 3)} [3], yaw {score(yaw, 1)} [1]; "
                    f"GNSS RTK xy by thirds {', '.join(score(t, 2) for t in thirds)} [2]"
                )
    print(f"source_nees_worst_ratio {max(ratios):.1f} ratio")


if __name__ == "__main__":
    main()
