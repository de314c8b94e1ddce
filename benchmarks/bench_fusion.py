"""Throughput and memory of the fusion stage on a synthetic stream (one core).

1. Filter core: measurement updates per second of the EKF (and UKF) over a mixed stream -- IMU at
   100 Hz (orientation and angular velocity, two measurements per message, as robot_localization
   splits them), wheel odometry at 50 Hz (vx, vy, vyaw) and a position fix at 5 Hz (x, y) -- each
   update including its prediction.
2. Localizer: peak RSS after 10 and after 60 minutes of the same stream fed as messages (queue,
   cycles at 30 Hz, outputs not kept), to show that memory stays flat.

The last line printed is ``ekf_updates_per_s N``.
"""

from __future__ import annotations

import argparse
import math
import resource
import time

import numpy as np

from vinenav.fusion import model
from vinenav.fusion.config import LocalizerConfig, SensorConfig
from vinenav.fusion.filter import Ekf, FilterBase, Measurement
from vinenav.fusion.localizer import Localizer
from vinenav.fusion.ukf import Ukf
from vinenav.types import ImuSample, OdometrySample


def mixed_measurements(seconds: float, rng: np.random.Generator) -> list[Measurement]:
    """Pre-built measurements of the mixed stream, in time order."""
    events: list[tuple[float, Measurement]] = []
    orient = np.array([3, 4, 5], dtype=np.intp)
    rates = np.array([9, 10, 11], dtype=np.intp)
    wheel = np.array([6, 7, 11], dtype=np.intp)
    fix = np.array([0, 1], dtype=np.intp)
    for k in range(int(seconds * 100)):
        t = k / 100.0
        events.append(
            (
                t,
                Measurement(
                    t,
                    orient,
                    [*rng.normal(0, 0.01, 3), 0, 0, 0.1 * t % 3],
                    np.eye(3) * 1e-4,
                    5.0,
                    "imu0_pose",
                ),
            )
        )
        events.append(
            (
                t,
                Measurement(
                    t,
                    rates,
                    [*rng.normal(0, 0.01, 3), 0, 0, 0.1],
                    np.eye(3) * 1e-4,
                    5.0,
                    "imu0_twist",
                ),
            )
        )
    for k in range(int(seconds * 50)):
        t = k / 50.0 + 0.003
        events.append(
            (
                t,
                Measurement(
                    t,
                    wheel,
                    np.array([1.0, 0.0, 0.1]) + rng.normal(0, 0.01, 3),
                    np.eye(3) * 1e-3,
                    5.0,
                    "odom0_twist",
                ),
            )
        )
    for k in range(int(seconds * 5)):
        t = k / 5.0 + 0.007
        events.append(
            (
                t,
                Measurement(
                    t,
                    fix,
                    np.array([10 * math.sin(0.1 * t), 10 * (1 - math.cos(0.1 * t))]),
                    np.eye(2) * 0.05,
                    5.0,
                    "odom1_pose",
                ),
            )
        )
    events.sort(key=lambda e: e[0])
    return [m for _, m in events]


def updates_per_second(flt: FilterBase, measurements: list[Measurement]) -> float:
    start = time.perf_counter()
    for m in measurements:
        flt.process_measurement(m)
    elapsed = time.perf_counter() - start
    if not np.all(np.isfinite(flt.state)):
        raise RuntimeError("non-finite state in benchmark")
    return len(measurements) / elapsed


def localizer_stream(localizer: Localizer, start_s: float, end_s: float) -> None:
    """Feed IMU (100 Hz), wheel odometry (50 Hz) and GPS odometry (5 Hz) messages."""
    eye3, eye6 = np.eye(3) * 1e-4, np.eye(6) * 1e-3
    zero = np.zeros(3)
    for k in range(int(start_s * 100), int(end_s * 100)):
        t = k / 100.0
        yaw = 0.1 * t
        imu = ImuSample(
            t,
            "base_link",
            model.quat_from_rpy(0, 0, yaw),
            eye3,
            np.array([0, 0, 0.1]),
            eye3,
            np.array([0, 0, 9.80665]),
            eye3,
        )
        localizer.feed("imu0", imu, t)
        if k % 2 == 0:
            odom = OdometrySample(
                t + 0.003,
                "odom",
                "base_link",
                zero,
                np.array([0, 0, 0, 1.0]),
                eye6,
                np.array([1.0, 0, 0]),
                np.array([0, 0, 0.1]),
                eye6,
            )
            localizer.feed("odom0", odom, t + 0.004)
        if k % 20 == 0:
            pos = np.array([10 * math.sin(yaw), 10 * (1 - math.cos(yaw)), 0.0])
            gps = OdometrySample(
                t + 0.007,
                "odom",
                "base_link",
                pos,
                np.array([0, 0, 0, 1.0]),
                eye6 * 50,
                zero,
                zero,
                eye6,
            )
            localizer.feed("odom1", gps, t + 0.008)


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=120.0, help="stream length for throughput")
    parser.add_argument("--minutes", type=float, default=60.0, help="stream length for memory")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    measurements = mixed_measurements(args.seconds, rng)
    ukf_rate = updates_per_second(Ukf(initial_covariance=np.full(15, 1.0)), measurements[:20000])
    ekf_rate = updates_per_second(Ekf(initial_covariance=np.full(15, 1.0)), measurements)
    print(
        f"stream: {len(measurements)} updates over {args.seconds:.0f} s "
        "(IMU 100 Hz x2, odom 50 Hz, fix 5 Hz)"
    )
    print(f"ukf_updates_per_s {ukf_rate:.0f}")
    imu = (False,) * 3 + (True,) * 3 + (False,) * 3 + (True,) * 3 + (False,) * 3
    wheel = (False,) * 6 + (True, True, False, False, False, True) + (False,) * 3
    gps = (True, True) + (False,) * 13
    config = LocalizerConfig(
        sensors=(
            SensorConfig("imu0", "imu", "/imu", imu),
            SensorConfig("odom0", "odom", "/wheel", wheel),
            SensorConfig("odom1", "odom", "/gps", gps),
        ),
        frequency=30.0,
        initial_estimate_covariance=np.full(15, 1.0),
    )
    localizer = Localizer(config)
    start = time.perf_counter()
    localizer_stream(localizer, 0.0, 600.0)
    rss_10 = peak_rss_mib()
    localizer_stream(localizer, 600.0, args.minutes * 60.0)
    localizer.finish()
    elapsed = time.perf_counter() - start
    rss_60 = peak_rss_mib()
    messages = sum(s.messages for s in localizer.stats.values())
    print(f"localizer_messages_per_s {messages / elapsed:.0f}")
    print(f"peak_rss_mib_at_10_min {rss_10:.1f}")
    print(f"peak_rss_mib_at_{args.minutes:.0f}_min {rss_60:.1f}")
    print(f"ekf_updates_per_s {ekf_rate:.0f}")


if __name__ == "__main__":
    main()
