"""IMU on a robot standing still: bias, white noise (Allan deviation), gravity, orientation."""

from __future__ import annotations

import numpy as np
import pytest

from vinenav.sim.scenario import Imu
from vinenav.sim.sensors.imu import ImuModel
from vinenav.sim.vehicle import VehicleState

RATE_HZ = 100.0
N_SAMPLES = 30_000  # 300 s


def _static_state(stamp_s: float) -> VehicleState:
    z3 = np.zeros(3)
    return VehicleState(
        stamp_s, np.array([1.0, 2.0, 0.2]), np.array([0.0, 0.0, 0.0, 1.0]), z3, z3, z3,
        np.zeros(4), np.zeros(4),
    )  # fmt: skip


def _record(spec: Imu, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    model = ImuModel(spec, np.random.default_rng(seed))
    gyro, accel, quats = [], [], []
    for k in range(N_SAMPLES):
        s = model.sample(_static_state(k / RATE_HZ))
        gyro.append(s.angular_velocity)
        accel.append(s.linear_acceleration)
        quats.append(s.quat_xyzw)
    return np.array(gyro), np.array(accel), np.array(quats)


def allan_deviation(x: np.ndarray, rate_hz: float, m: int) -> np.ndarray:
    """Overlapping Allan deviation of rate samples ``x`` (N, k) at cluster size ``m``."""
    tau = m / rate_hz
    theta = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)]) / rate_hz
    d = theta[2 * m :] - 2.0 * theta[m:-m] + theta[: -2 * m]
    return np.sqrt(np.mean(d**2, axis=0) / (2.0 * tau**2))


@pytest.fixture(scope="module")
def static_default():
    spec = Imu(gyro_bias_rad_s=(0.01, -0.02, 0.005), accel_bias_m_s2=(0.1, -0.05, 0.2))
    return spec, _record(spec)


def test_static_bias_and_gravity(static_default):
    spec, (gyro, accel, _) = static_default
    T = N_SAMPLES / RATE_HZ
    # the walk moves the bias by about K·sqrt(T/3) on average over the run
    tol_g = 4.0 * (spec.gyro_noise_density / np.sqrt(T) + spec.gyro_bias_walk * np.sqrt(T))
    np.testing.assert_allclose(gyro.mean(axis=0), spec.gyro_bias_rad_s, atol=tol_g)
    tol_a = 4.0 * (spec.accel_noise_density / np.sqrt(T) + spec.accel_bias_walk * np.sqrt(T))
    expected = np.array(spec.accel_bias_m_s2) + np.array([0.0, 0.0, spec.gravity_m_s2])
    np.testing.assert_allclose(accel.mean(axis=0), expected, atol=tol_a)


@pytest.mark.parametrize("tau_s", [0.1, 1.0])
def test_white_noise_matches_the_density(static_default, tau_s):
    spec, (gyro, accel, _) = static_default
    m = int(tau_s * RATE_HZ)
    adev_g = allan_deviation(gyro, RATE_HZ, m)
    adev_a = allan_deviation(accel, RATE_HZ, m)
    # angle/velocity random walk: sigma(tau) = N / sqrt(tau) (the bias walk adds < 1 % here)
    np.testing.assert_allclose(adev_g, spec.gyro_noise_density / np.sqrt(tau_s), rtol=0.1)
    np.testing.assert_allclose(adev_a, spec.accel_noise_density / np.sqrt(tau_s), rtol=0.1)
    per_sample = np.std(np.diff(gyro, axis=0), axis=0) / np.sqrt(2.0)
    np.testing.assert_allclose(per_sample, spec.gyro_noise_density * np.sqrt(RATE_HZ), rtol=0.05)


def test_bias_random_walk_shows_at_long_tau():
    spec = Imu(gyro_noise_density=1e-5, gyro_bias_walk=1e-3, accel_noise_density=1e-5,
               accel_bias_walk=2e-3)  # fmt: skip
    gyro, accel, _ = _record(spec, seed=5)
    tau_s = 10.0
    m = int(tau_s * RATE_HZ)
    # rate random walk: sigma(tau) = K sqrt(tau / 3)
    expected_g = spec.gyro_bias_walk * np.sqrt(tau_s / 3.0)
    expected_a = spec.accel_bias_walk * np.sqrt(tau_s / 3.0)
    np.testing.assert_allclose(allan_deviation(gyro, RATE_HZ, m), expected_g, rtol=0.35)
    np.testing.assert_allclose(allan_deviation(accel, RATE_HZ, m), expected_a, rtol=0.35)


def test_orientation_error_matches_its_std(static_default):
    spec, (_, _, quats) = static_default
    from scipy.spatial.transform import Rotation

    rpy = Rotation.from_quat(quats).as_euler("xyz")
    # a Gauss–Markov error with a 10 s time constant over 300 s: the std is good to ~20 %
    np.testing.assert_allclose(np.std(rpy, axis=0), spec.orientation_std_rad, rtol=0.3)
    assert np.max(np.abs(np.mean(rpy, axis=0)) / spec.orientation_std_rad) < 1.0


def test_steady_turn_gives_centripetal_force_and_yaw_rate():
    from vinenav.sim.scenario import Terrain as TerrainSpec
    from vinenav.sim.scenario import Vehicle
    from vinenav.sim.terrain import make_terrain
    from vinenav.sim.vehicle import SkidSteerVehicle

    terrain = make_terrain(
        TerrainSpec(bump_amplitude_m=0.0), (-20, -20, 20, 20), np.random.default_rng(0)
    )
    vehicle = SkidSteerVehicle(
        Vehicle(slip_noise_std=0.0), terrain, (0.0, 0.0, 0.0), 0.02, np.random.default_rng(0)
    )
    quiet = Imu(gyro_noise_density=0.0, gyro_bias_walk=0.0, gyro_bias_rad_s=(0.0, 0.0, 0.0),
                accel_noise_density=0.0, accel_bias_walk=0.0, accel_bias_m_s2=(0.0, 0.0, 0.0),
                orientation_std_rad=(0.0, 0.0, 0.0))  # fmt: skip
    model = ImuModel(quiet, np.random.default_rng(0))
    for _ in range(300):
        state = vehicle.step(0.01, 0.5, 0.5)
    sample = model.sample(state)
    v_x, v_y = state.velocity_body[:2]
    w = state.omega_body[2]
    lever = np.array(quiet.mount.xyz_m)
    assert sample.angular_velocity[2] == pytest.approx(w, rel=1e-6)
    # specific force of a steady turn: ω × v (+ the lever arm's ω²r inwards), gravity up
    assert sample.linear_acceleration[1] == pytest.approx(w * v_x + w * w * lever[1], rel=0.02)
    assert sample.linear_acceleration[0] == pytest.approx(-w * v_y - w * w * lever[0], abs=2e-3)
    assert sample.linear_acceleration[2] == pytest.approx(9.80665, abs=1e-6)
