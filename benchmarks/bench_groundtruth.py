"""Scans per second of the LiDAR ground truth (goal ≥ 2,000 scans/s: 80× a 25 Hz scanner).

Input: 3,000 scans (2 minutes at 25 Hz) ray-traced along the thesis' alley — three reflective
posts 3 m apart plus two rows of vine trunks, 541 beams over 270°, 12 mm range noise and a 20 mm
range offset — made once, in memory. Timed (median of 5 runs, the same scans each time):

* ``lsq``: the default method as ``vinenav groundtruth`` runs it — batched reflector extraction,
  tracking, batched least squares, range-offset estimation and the second solve;
* baseline ``lsq, one scan at a time``: the same with the extraction called per scan, as a
  streaming node would (what the batching buys);
* ``thesis``: extraction plus the published method;
* end to end: the ``vinenav groundtruth`` program on a rosbag2 (MCAP) of the same scans, start-up
  and bag decoding included (one run per repeat, median).

Wall-clock medians; the CPU-time rate of ``lsq`` is printed too (on a shared, loaded machine the
wall clock also measures the other processes). Last line:
``groundtruth_lsq_scans_per_s <median> scans/s``.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks._common import BIN, run_timed
from tests.groundtruth.scans import THESIS_LANDMARKS, laser_pose, ray_trace, vine_trunks, world

from vinenav.groundtruth.landmark_map import LandmarkMap
from vinenav.groundtruth.range_offset import estimate_range_offset
from vinenav.groundtruth.reflectors import ReflectorOptions, extract_reflectors, with_range_offset
from vinenav.groundtruth.scan_localizer import localize_scans, relocalize
from vinenav.groundtruth.thesis_method import thesis_trajectory
from vinenav.io.landmarks import LandmarkTable, landmarks_text
from vinenav.io.rosbag.write import BagWriter
from vinenav.types import LaserScanSample, StaticTransform

N_SCANS = 3000
REPEATS = 5
MOUNT = np.array([0.35, 0.0, 0.0])
LANDMARKS = LandmarkMap(
    ("lm0", "lm1", "lm2"), THESIS_LANDMARKS, np.full(3, 0.05), np.zeros((3, 2, 2))
)


def make_scans() -> tuple[list[LaserScanSample], np.ndarray]:
    """The thesis drive from 3 m before the first post to past the second, weaving gently."""
    rng = np.random.default_rng(0)
    x = np.linspace(3.0, 9.4, N_SCANS)
    truth = np.column_stack((x, 0.1 * np.sin(x), np.arctan(0.1 * np.cos(x))))
    centres, radii, inten = world(THESIS_LANDMARKS, 0.05, vine_trunks())
    scans = [
        ray_trace(laser_pose(p, MOUNT), centres, radii, inten, stamp_s=100.0 + 0.04 * k, rng=rng,
                  sigma_m=0.012, offset_m=0.02)
        for k, p in enumerate(truth)
    ]  # fmt: skip
    return scans, truth


def lsq(scans: list[LaserScanSample], prior: np.ndarray, per_scan: bool = False) -> int:
    options = ReflectorOptions()
    if per_scan:
        refl = [extract_reflectors([scan], options)[0] for scan in scans]
    else:
        refl = extract_reflectors(scans, options)
    first = localize_scans(refl, MOUNT, LANDMARKS, prior_pose=prior)
    offset = estimate_range_offset(refl, first, MOUNT)
    final = (
        first
        if offset is None
        else relocalize(with_range_offset(refl, offset.offset_m), MOUNT, first)
    )
    return int(final.ok.sum())


def thesis(scans: list[LaserScanSample], prior: np.ndarray) -> int:
    result = thesis_trajectory(extract_reflectors(scans), MOUNT, prior)
    return int(np.isfinite(result.poses[:, 0]).sum())


def median_rate(work: Callable[[], int]) -> tuple[float, float, int]:
    """Scans per second of wall time and of CPU time (medians), and the poses produced."""
    walls, cpus, poses = [], [], 0
    for _ in range(REPEATS):
        start, cpu = time.perf_counter(), time.process_time()
        poses = work()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return N_SCANS / statistics.median(walls), N_SCANS / statistics.median(cpus), poses


def end_to_end(scans: list[LaserScanSample], folder: Path) -> float:
    bag = folder / "run"
    with BagWriter(bag) as writer:
        writer.write_static_transforms(
            [
                StaticTransform(
                    "base_link", "laser", np.array([0.35, 0.0, 0.3]), np.array([0, 0, 0, 1.0])
                )
            ]
        )
        for scan in scans:
            writer.write("/scan", scan)
    table = LandmarkTable(LANDMARKS.ids, LANDMARKS.positions_xy, LANDMARKS.radii_m)
    (bag / "landmarks.csv").write_text(landmarks_text(table), encoding="utf-8")
    cmd = [str(BIN / "vinenav"), "groundtruth", str(bag), "--initial-pose", "3", "0", "0",
           "--tum", str(folder / "gt.tum")]  # fmt: skip
    walls = [run_timed(cmd)[0] for _ in range(3)]
    return N_SCANS / statistics.median(walls)


def main() -> None:
    scans, truth = make_scans()
    prior = truth[0]
    rate, cpu_rate, poses = median_rate(lambda: lsq(scans, prior))
    base_rate, _, base_poses = median_rate(lambda: lsq(scans, prior, per_scan=True))
    thesis_rate, _, thesis_poses = median_rate(lambda: thesis(scans, prior))
    with tempfile.TemporaryDirectory() as tmp:
        e2e = end_to_end(scans, Path(tmp))
    print(f"scans: {N_SCANS} (541 beams), repeats: {REPEATS}")
    print(
        f"lsq (batched):             {rate:9.0f} scans/s  ({poses} poses, {rate / 25:.0f}x 25 Hz)"
    )
    print(f"lsq (batched), CPU time:   {cpu_rate:9.0f} scans/s  (what a loaded machine hides)")
    print(f"lsq, one scan at a time:   {base_rate:9.0f} scans/s  ({base_poses} poses) [baseline]")
    print(f"  batching speed-up:       {rate / base_rate:9.2f}x")
    print(f"thesis method:             {thesis_rate:9.0f} scans/s  ({thesis_poses} positions)")
    print(f"vinenav groundtruth (bag): {e2e:9.0f} scans/s  (start-up and MCAP decoding included)")
    print(f"groundtruth_lsq_scans_per_s {rate:.0f} scans/s")


if __name__ == "__main__":
    main()
