"""Wall time and memory of ``vinenav evaluate`` against evo on the same inputs, in the same run.

Cases: two small real TUM files (freiburg1_xyz ground truth and an RGBD-SLAM estimate, ATE only:
start-up dominates), KITTI 00 (4541 poses, ORB-SLAM estimate; from ../shared/data/evo) and a
synthetic 1,000,000-pose TUM pair. Work: ATE plus RPE at three deltas (metres along the path), SE(3)
alignment, no RE and no report, which is what evo_ape + three evo_rpe runs compute. Both tools are
timed as the programs a user runs (interpreter start-up included), median of several runs.

Last line: ``evaluate_1m_poses_s <median seconds> s``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks._common import BIN, median_of

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "evo"
KITTI_DELTAS = ("10", "50", "100")
BIG_DELTAS = ("1", "5", "20")
BIG_N = 1_000_000


def vinenav_cmd(fmt: str, ref: Path, est: Path, deltas: tuple[str, ...]) -> list[str]:
    json_out = Path(tempfile.gettempdir()) / "vinenav_bench_evaluate.json"
    return [
        str(BIN / "vinenav"),
        "evaluate",
        str(ref),
        str(est),
        "--format",
        fmt,
        "--align",
        "se3",
        "--delta",
        *deltas,
        "--delta-unit",
        "m",
        "--no-re",
        "--json",
        str(json_out),
        "--overwrite",
    ]


def evo_cmds(fmt: str, ref: Path, est: Path, deltas: tuple[str, ...]) -> list[list[str]]:
    common = [fmt, str(ref), str(est), "-a", "--no_warnings", "--silent"]
    cmds = [[str(BIN / "evo_ape"), *common]]
    cmds += [[str(BIN / "evo_rpe"), *common, "-d", d, "-u", "m"] for d in deltas]
    return cmds


def write_big_pair(folder: Path) -> tuple[Path, Path]:
    """A 1 M-pose 100 Hz reference (about 10 km) and a noisy, rigidly moved estimate."""
    rng = np.random.default_rng(0)
    t = 1.0e9 + np.arange(BIG_N) / 100.0
    s = np.arange(BIG_N) / 2000.0
    xyz = np.column_stack((300 * np.sin(s), 200 * np.sin(2 * s), 2 * np.sin(0.3 * s)))
    yaw = np.arctan2(np.gradient(xyz[:, 1]), np.gradient(xyz[:, 0]))
    quat = np.column_stack((np.zeros(BIG_N), np.zeros(BIG_N), np.sin(yaw / 2), np.cos(yaw / 2)))
    ref = folder / "big_ref.txt"
    est = folder / "big_est.txt"
    np.savetxt(ref, np.column_stack((t, xyz, quat)), fmt="%.6f")
    c, s_ = np.cos(0.3), np.sin(0.3)
    moved = xyz @ np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]]).T + [10.0, -4.0, 1.0]
    moved += rng.normal(0.0, 0.05, moved.shape)
    quat_est = np.column_stack(
        (np.zeros(BIG_N), np.zeros(BIG_N), np.sin((yaw + 0.3) / 2), np.cos((yaw + 0.3) / 2))
    )
    np.savetxt(est, np.column_stack((t, moved, quat_est)), fmt="%.6f")
    return ref, est


def small_case() -> tuple[float, float, float]:
    """Median seconds of ``vinenav evaluate``, of ``evo_ape`` on the two fr1_xyz files, and of a
    process that only imports numpy, typer and rich's console and table (the floor of any command
    built on them that prints a table)."""
    folder = Path(__file__).resolve().parents[1] / "examples" / "tum_freiburg1_xyz"
    ref, est = folder / "freiburg1_xyz-groundtruth.txt", folder / "freiburg1_xyz-rgbdslam.txt"
    ours = [str(BIN / "vinenav"), "evaluate", str(ref), str(est), "--align", "se3", "--no-re"]
    evo = [str(BIN / "evo_ape"), "tum", str(ref), str(est), "-a", "--no_warnings", "--silent"]
    floor = [str(BIN / "python"), "-c", "import numpy, typer, rich.console, rich.table"]
    return (
        median_of([ours], repeats=7)[0],
        median_of([evo], repeats=7)[0],
        median_of([floor], repeats=7)[0],
    )


def main() -> None:
    ours_s, evo_s, floor_s = small_case()
    print(
        f"fr1_xyz (two small TUM files, ATE): vinenav {ours_s:.3f} s, evo_ape {evo_s:.3f} s, "
        f"ratio {ours_s / evo_s:.3f} (goal <= 0.3); importing numpy, typer and rich alone "
        f"{floor_s:.3f} s, ratio {floor_s / evo_s:.3f}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        kitti = (SHARED / "KITTI_00_gt.txt", SHARED / "KITTI_00_ORB.txt")
        ours_k, mem_k = median_of([vinenav_cmd("kitti", *kitti, KITTI_DELTAS)], repeats=5)
        evo_k, _ = median_of(evo_cmds("kitti", *kitti, KITTI_DELTAS), repeats=5)
        print(
            f"KITTI_00 4541 poses: vinenav {ours_k:.3f} s (peak {mem_k:.0f} MiB), "
            f"evo {evo_k:.3f} s, ratio {ours_k / evo_k:.3f}"
        )
        ref, est = write_big_pair(folder)
        ours_b, mem_b = median_of([vinenav_cmd("tum", ref, est, BIG_DELTAS)], repeats=3)
        evo_b, mem_evo = median_of(evo_cmds("tum", ref, est, BIG_DELTAS), repeats=1)
        print(
            f"synthetic {BIG_N} poses: vinenav {ours_b:.3f} s (peak {mem_b:.0f} MiB), "
            f"evo {evo_b:.3f} s (peak {mem_evo:.0f} MiB), ratio {ours_b / evo_b:.3f}"
        )
        print(f"evaluate_small_vs_evo_ratio {ours_s / evo_s:.3f} x")
        print(f"evaluate_vs_evo_kitti_ratio {ours_k / evo_k:.3f} x")
        print(f"evaluate_1m_peak_rss_mib {mem_b:.0f} MiB")
        print(f"evaluate_1m_poses_s {ours_b:.3f} s")


if __name__ == "__main__":
    main()
