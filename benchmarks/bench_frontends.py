"""Throughput of the GNSS front-end: NMEA lines/s and NavSatFix → odometry conversions/s.

Cases, each the median of several runs, each with a baseline timed in the same run:
- NMEA: a 400,000-line log made of the real Trimble RTK log (../shared/data/gnss/nmea-rtk.log,
  GGA + RMC, its '#' header lines kept) repeated; ``vinenav.io.gnss_logs.read_nmea`` (file read,
  checksums, fields, NavSatFix samples) against ``pynmea2.parse`` of the same lines (parsing
  only, no samples built). Goal: ≥ 200,000 lines/s.
- Conversion: 20,000 fixes of a synthetic drive through ``NavsatTransform.update`` (local ENU,
  lever arm and IMU heading) against the bare ``pymap3d.geodetic2enu`` call per fix.

Last line: ``nmea_lines_per_s <median> lines/s``.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pymap3d
import pynmea2
from scipy.spatial.transform import Rotation

from vinenav.io.gnss_logs import read_nmea
from vinenav.odometry.gnss import NavsatConfig, NavsatTransform
from vinenav.types import ImuSample, NavSatFixSample, StaticTransform

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "gnss"
N_LINES = 400_000
N_FIXES = 20_000
REPEATS = 5


def median_time(func: object, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()  # type: ignore[operator]
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def bench_nmea(folder: Path) -> tuple[float, float]:
    source = (SHARED / "nmea-rtk.log").read_bytes().splitlines(keepends=True)
    lines = (source * (N_LINES // len(source) + 1))[:N_LINES]
    path = folder / "big.nmea"
    path.write_bytes(b"".join(lines))
    sentences = [ln.decode().strip() for ln in lines if ln.startswith(b"$")]
    ours = median_time(lambda: read_nmea(path))
    base = median_time(lambda: [pynmea2.parse(s, check=True) for s in sentences], repeats=3)
    return N_LINES / ours, len(sentences) / base


def bench_conversion() -> tuple[float, float]:
    origin = (38.0, 23.9, 150.0)
    rng = np.random.default_rng(0)
    east = np.cumsum(rng.normal(0.1, 0.01, N_FIXES))
    north = np.cumsum(rng.normal(0.05, 0.01, N_FIXES))
    lat, lon, alt = pymap3d.enu2geodetic(east, north, np.zeros(N_FIXES), *origin)
    cov = np.diag([4e-4, 4e-4, 1.6e-3])
    fixes = [NavSatFixSample(1.0 + 0.2 * i, "gps_link", float(lat[i]), float(lon[i]),
                             float(alt[i]), 2, cov, 2, 4) for i in range(N_FIXES)]  # fmt: skip
    q = Rotation.from_euler("z", 0.4).as_quat()
    imu = ImuSample(0.5, "imu_link", q, np.eye(3) * 1e-4, np.zeros(3), np.eye(3), np.zeros(3),
                    np.eye(3))  # fmt: skip
    tfs = [
        StaticTransform(
            "base_link", "gps_link", np.array([-0.2, 0.1, 0.6]), np.array([0, 0, 0, 1.0])
        )
    ]

    def convert() -> None:
        navsat = NavsatTransform(NavsatConfig(), tfs)
        navsat.feed_imu(imu)
        for fix in fixes:
            navsat.update(fix)

    def baseline() -> None:
        for fix in fixes:
            pymap3d.geodetic2enu(fix.latitude_deg, fix.longitude_deg, fix.altitude_m, *origin)

    return N_FIXES / median_time(convert), N_FIXES / median_time(baseline)


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        nmea, pynmea = bench_nmea(Path(folder))
    conv, bare = bench_conversion()
    print(f"pynmea2_parse_lines_per_s {pynmea:.0f} lines/s (baseline)")
    print(f"navsat_conversions_per_s {conv:.0f} conversions/s "
          f"(bare pymap3d.geodetic2enu: {bare:.0f}/s)")  # fmt: skip
    print(f"goal >= 200000 lines/s: {'met' if nmea >= 200_000 else 'NOT met'} "
          f"({nmea / pynmea:.1f}x pynmea2)")  # fmt: skip
    print(f"nmea_lines_per_s {nmea:.0f} lines/s")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
