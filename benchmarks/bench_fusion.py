"""Throughput and memory of the fusion stage on a synthetic stream (one core).

1. Filter core: measurement updates per second of the EKF (and UKF) over a mixed stream -- IMU at
   100 Hz (orientation and angular velocity, two measurements per message, as robot_localization
   splits them), wheel odometry at 50 Hz (vx, vy, vyaw) and a position fix at 5 Hz (x, y) -- each
   update including its prediction. In the same run, the same stream goes through
   :class:`DenseEkf`, a straightforward dense-matrix EKF written here as the baseline, and the two
   final states are compared.
2. Localizer: messages per second of the same stream fed as messages (queue, cycles at 30 Hz,
   measurement building), then peak RSS after 10 and after 60 minutes of it, to show that memory
   stays flat.

Rates are medians of ``--runs`` runs (interleaved, so that a noisy neighbour hits every variant
alike), by wall time and, in parentheses, by this process's CPU time (what a shared machine's
other load distorts least). The last line printed is ``ekf_updates_per_s N`` (wall time).
"""

from __future__ import annotations

import argparse
import math
import resource
import statistics
import time
from collections.abc import Callable

import numpy as np

from vinenav import geometry
from vinenav.filter_params import STATE_SIZE, FilterParams, SensorParams
from vinenav.fusion import model
from vinenav.fusion.ekf import Ekf
from vinenav.fusion.filter import Measurement
from vinenav.fusion.localizer import Localizer
from vinenav.fusion.model import Array
from vinenav.fusion.ukf import Ukf
from vinenav.types import ImuSample, OdometrySample


def mixed_measurements(seconds: float, rng: np.random.Generator) -> list[Measurement]:
    """Pre-built measurements of the mixed stream (a 10 m circle at 1 m/s), in time order."""
    events: list[tuple[float, int, Measurement]] = []
    orient = np.array([3, 4, 5], dtype=np.intp)
    rates = np.array([9, 10, 11], dtype=np.intp)
    wheel = np.array([6, 7, 11], dtype=np.intp)
    fix = np.array([0, 1], dtype=np.intp)

    def add(t: float, idx: np.ndarray, values: Array, variance: float, sensor: str) -> None:
        cov = np.eye(idx.size) * variance
        events.append((t, len(events), Measurement(t, idx, values, cov, 5.0, sensor)))

    for k in range(int(seconds * 100)):
        t = k / 100.0
        yaw = model.wrap_angle(0.1 * t)
        add(t, orient, np.array([*rng.normal(0, 0.01, 2), yaw]), 1e-4, "imu0_pose")
        add(t, rates, np.array([*rng.normal(0, 0.01, 2), 0.1]), 1e-4, "imu0_twist")
    for k in range(int(seconds * 50)):
        t = k / 50.0 + 0.003
        add(t, wheel, np.array([1.0, 0.0, 0.1]) + rng.normal(0, 0.01, 3), 1e-3, "odom0_twist")
    for k in range(int(seconds * 5)):
        t = k / 5.0 + 0.007
        pos = np.array([10 * math.sin(0.1 * t), 10 * (1 - math.cos(0.1 * t))])
        add(t, fix, pos, 0.05, "odom1_pose")
    events.sort(key=lambda e: (e[0], e[1]))
    return [m for _, _, m in events]


class DenseEkf:
    """The baseline: a textbook dense EKF over the same model, as the filter core used to be.

    ``F`` and ``J`` from :func:`~vinenav.fusion.model.transfer_and_jacobian`; ``x = F x``,
    ``P = J P Jᵀ + Q dt``; a dense (m, 15) selector ``H``; ``S = H P Hᵀ + R``, ``S⁻¹`` by LAPACK,
    ``K = P Hᵀ S⁻¹``, the Mahalanobis gate, ``x += K ν`` and the Joseph form
    ``P = (I - K H) P (I - K H)ᵀ + K R Kᵀ`` with full 15x15 products. Inputs are checked for
    NaN/inf (the stream has none); time handling as :class:`~vinenav.fusion.filter.FilterBase`.
    """

    def __init__(self, initial_covariance: Array) -> None:
        self.Q = Ekf().process_noise
        self.x = np.zeros(STATE_SIZE)
        self.P = np.diag(initial_covariance).astype(np.float64)
        self.F, self.J = model.new_transfer(), model.new_transfer()
        self.initialized = False
        self.last_time_s = -math.inf

    def wrap(self, x: Array) -> None:
        for i in model.ANGLES:
            x[i] = model.wrap_angle(float(x[i]))

    def process_measurement(self, meas: Measurement) -> bool:
        idx, z, R = meas.indices, np.asarray(meas.values), meas.covariance
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(R))):
            return False
        R = 0.5 * (R + R.T)
        if not self.initialized:
            self.x[idx] = z
            self.P[np.ix_(idx, idx)] = R
            self.initialized, self.last_time_s = True, meas.stamp_s
            return True
        dt = meas.stamp_s - self.last_time_s
        if dt > 0.0:
            model.transfer_and_jacobian(self.x, dt, self.F, self.J)
            self.x = self.F @ self.x
            self.wrap(self.x)
            self.P = self.J @ self.P @ self.J.T + self.Q * dt
            self.last_time_s = meas.stamp_s
        H = np.zeros((idx.size, STATE_SIZE))
        H[np.arange(idx.size), idx] = 1.0
        S = H @ self.P @ H.T + R
        S_inv = np.linalg.inv(S)
        nu = z - H @ self.x
        for k, i in enumerate(idx.tolist()):
            if i in model.ANGLES:
                nu[k] = model.wrap_angle(float(nu[k]))
        if float(nu @ S_inv @ nu) >= meas.mahalanobis_threshold**2:
            return False
        K = self.P @ H.T @ S_inv
        self.x = self.x + K @ nu
        self.wrap(self.x)
        A = np.eye(STATE_SIZE) - K @ H
        P = A @ self.P @ A.T + K @ R @ K.T
        self.P = 0.5 * (P + P.T)
        return True


def updates_per_second(
    process: Callable[[Measurement], object], stream: list[Measurement]
) -> tuple[float, float]:
    """Rates by wall time and by this process's CPU time (immune to a neighbour's load)."""
    start, cpu = time.perf_counter(), time.process_time()
    for m in stream:
        process(m)
    return len(stream) / (time.perf_counter() - start), len(stream) / (time.process_time() - cpu)


def localizer_config() -> FilterParams:
    imu = (False,) * 3 + (True,) * 3 + (False,) * 3 + (True,) * 3 + (False,) * 3
    wheel = (False,) * 6 + (True, True, False, False, False, True) + (False,) * 3
    gps = (True, True) + (False,) * 13
    return FilterParams(
        sensors=(
            SensorParams("imu0", "imu", "/imu", imu),
            SensorParams("odom0", "odom", "/wheel", wheel),
            SensorParams("odom1", "odom", "/gps", gps),
        ),
        frequency=30.0,
        initial_estimate_covariance=np.full(15, 1.0),
    )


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
            geometry.quat_from_rpy(0, 0, yaw),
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


def localizer_rate(seconds: float) -> tuple[float, float]:
    """Messages per second (wall, CPU) through a fresh localizer over ``seconds`` of the stream."""
    localizer = Localizer(localizer_config())
    start, cpu = time.perf_counter(), time.process_time()
    localizer_stream(localizer, 0.0, seconds)
    localizer.finish()
    elapsed, cpu_elapsed = time.perf_counter() - start, time.process_time() - cpu
    messages = sum(s.messages for s in localizer.stats.values())
    return messages / elapsed, messages / cpu_elapsed


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=120.0, help="stream length for throughput")
    parser.add_argument("--minutes", type=float, default=60.0, help="stream length for memory")
    parser.add_argument("--runs", type=int, default=5, help="runs per rate (the median is shown)")
    parser.add_argument("--ukf-updates", type=int, default=6000, help="UKF stream prefix length")
    args = parser.parse_args()
    stream = mixed_measurements(args.seconds, np.random.default_rng(0))
    print(
        f"stream: {len(stream)} updates over {args.seconds:.0f} s "
        f"(IMU 100 Hz x2, odom 50 Hz, fix 5 Hz); medians of {args.runs} runs"
    )
    rates: dict[str, list[tuple[float, float]]] = {
        "dense": [],
        "ekf": [],
        "ukf": [],
        "localizer": [],
    }
    for _ in range(args.runs):
        dense = DenseEkf(np.full(15, 1.0))
        rates["dense"].append(updates_per_second(dense.process_measurement, stream))
        ekf = Ekf(initial_covariance=np.full(15, 1.0))
        rates["ekf"].append(updates_per_second(ekf.process_measurement, stream))
        ukf = Ukf(initial_covariance=np.full(15, 1.0))
        rates["ukf"].append(updates_per_second(ukf.process_measurement, stream[: args.ukf_updates]))
        rates["localizer"].append(localizer_rate(min(args.seconds, 60.0 * args.minutes)))
        if not np.all(np.isfinite(ekf.state)):
            raise RuntimeError("non-finite state in benchmark")
    med = {name: statistics.median(w for w, _ in values) for name, values in rates.items()}
    cpu = {name: statistics.median(c for _, c in values) for name, values in rates.items()}
    print(f"ekf_vs_dense_max_abs_state_diff {np.abs(ekf.state - dense.x).max():.1e}")
    for name, label in (("dense", "dense_ekf_baseline_updates"), ("ukf", "ukf_updates")):
        print(f"{label}_per_s {med[name]:.0f}  (by CPU time: {cpu[name]:.0f})")
    print(f"localizer_messages_per_s {med['localizer']:.0f}  (by CPU time: {cpu['localizer']:.0f})")
    localizer = Localizer(localizer_config())
    localizer_stream(localizer, 0.0, min(600.0, args.minutes * 60.0))
    rss_10 = peak_rss_mib()
    localizer_stream(localizer, 600.0, args.minutes * 60.0)
    localizer.finish()
    print(f"peak_rss_mib_at_10_min {rss_10:.1f}")
    print(f"peak_rss_mib_at_{args.minutes:.0f}_min {peak_rss_mib():.1f}")
    print(f"ekf_speedup_vs_dense_baseline {med['ekf'] / med['dense']:.2f}")
    print(f"ekf_updates_per_s_by_cpu_time {cpu['ekf']:.0f}")
    print(f"ekf_updates_per_s {med['ekf']:.0f}")


if __name__ == "__main__":
    main()
