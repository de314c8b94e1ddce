"""Wall time, real-time factor and peak memory of ``vinenav simulate --preset thesis_straight``.

The thesis run is 22.5 s simulated with the default sensors (camera 640x480 at 15 fps, LiDAR 25 Hz,
IMU 100 Hz, wheels 50 Hz, GNSS 5 Hz, ground truth 100 Hz). The same run without the camera is the
baseline measured in the same session. Each case is timed as the program a user runs (interpreter
start-up and world building included), median of several runs (``--repeats N``, default 3); CPU
seconds are printed beside wall seconds, since other work on the machine stretches the latter. Goals
(issue 5): real-time factor >= 0.375 with the camera (<= 60 s), >= 10 without it; peak RSS < 1.5 GB.
Also printed: the GFTT corner count (quality 0.01, min distance 7) of a frame in mid-run.

Last line: ``sim_rtf <median real-time factor with the camera> x``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from vinenav.io.rosbag.read import read_samples

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks._common import BIN

SIM_S = 22.5
COLOR = "/camera/color/image_raw"


def command(out: Path, camera: bool) -> list[str]:
    cmd = [str(BIN / "vinenav"), "simulate", "--preset", "thesis_straight", "--out", str(out)]
    return cmd if camera else [*cmd, "--no-camera"]


def tree_rss_mib(root: int) -> float:
    """Resident memory of ``root`` and all its descendants (render workers), MiB."""
    parents: dict[int, int] = {}
    rss_kib: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            status = (entry / "status").read_text()
        except OSError:
            continue
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        pid = int(entry.name)
        parents[pid] = int(fields["PPid"])
        rss_kib[pid] = int(fields.get("VmRSS", "0 kB").split()[0])
    total, stack = 0, [root]
    while stack:
        pid = stack.pop()
        total += rss_kib.get(pid, 0)
        stack += [child for child, parent in parents.items() if parent == pid]
    return total / 1024.0


def run_measured(cmd: list[str]) -> tuple[float, float, float]:
    """Wall seconds, CPU seconds (the command and its reaped workers) and peak RSS of the whole
    process tree (sampled every 0.1 s, MiB) of one run of ``cmd``."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    peak = 0.0
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        peak = max(peak, tree_rss_mib(proc.pid))
        time.sleep(0.1)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        err = proc.stderr.read().decode() if proc.stderr else ""
        raise RuntimeError(f"{' '.join(cmd)} failed: {err[-2000:]}")
    peak = max(peak, usage.ru_maxrss / 1024.0)
    return wall, usage.ru_utime + usage.ru_stime, peak


def timed(out: Path, camera: bool, repeats: int) -> tuple[float, float, float]:
    """Median wall and CPU seconds and the peak tree RSS (MiB) over ``repeats`` fresh runs."""
    walls, cpus, peak = [], [], 0.0
    for _ in range(repeats):
        shutil.rmtree(out, ignore_errors=True)
        wall, cpu, rss = run_measured(command(out, camera))
        walls.append(wall)
        cpus.append(cpu)
        peak = max(peak, rss)
    return float(np.median(walls)), float(np.median(cpus)), peak


def gftt_corners(bag: Path, frame_index: int = 170) -> int:
    """Corners in the ``frame_index``-th colour frame (about 11 s into the run)."""
    for k, image in enumerate(m.sample for m in read_samples(bag, [COLOR])):
        if k == frame_index:
            gray = cv2.cvtColor(np.asarray(image.data), cv2.COLOR_RGB2GRAY)
            corners = cv2.goodFeaturesToTrack(gray, 5000, 0.01, 7)
            return 0 if corners is None else len(corners)
    return 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="vinenav_bench_sim_") as tmp:
        out = Path(tmp) / "run"
        base_wall, base_cpu, base_rss = timed(out, camera=False, repeats=args.repeats)
        print(f"no camera (baseline): {base_wall:.2f} s wall, RTF {SIM_S / base_wall:.2f} "
              f"({base_cpu:.2f} s CPU), peak RSS {base_rss:.0f} MiB (goal RTF >= 10)")  # fmt: skip
        cam_wall, cam_cpu, cam_rss = timed(out, camera=True, repeats=args.repeats)
        print(f"with camera: {cam_wall:.2f} s wall, RTF {SIM_S / cam_wall:.3f} ({cam_cpu:.2f} s "
              f"CPU in all processes), peak RSS {cam_rss:.0f} MiB of all processes "
              f"(goal <= 60 s, RTF >= 0.375, RSS < 1536 MiB)")  # fmt: skip
        print(f"camera cost: {cam_wall / base_wall:.1f}x the baseline run")
        print(f"gftt corners in a mid-run frame: {gftt_corners(out)} (goal >= 500)")
    print(f"sim_rtf {SIM_S / cam_wall:.3f} x")


if __name__ == "__main__":
    main()
