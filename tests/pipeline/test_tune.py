"""``vinenav tune``: recovery of known noise, the search, the YAML it writes, test2.bag."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from vinenav.errors import InputError
from vinenav.filter_params import FilterParams, SensorParams
from vinenav.fusion.consistency import InnovationLog
from vinenav.io.rl_params import read_rl_params
from vinenav.pipeline.fuse import FuseRequest, run_fuse
from vinenav.pipeline.tune import (
    Recording,
    TuneRequest,
    compass_search,
    configured,
    run_tune,
    score,
    tune_recording,
)
from vinenav.types import PoseSample, TwistSample

RL = "robot_localization"
# A planar robot: position fixes at 5 Hz reported with σ 0.1 m but drawn with a variance 0.3 x
# that, body velocities at 20 Hz reported with σ 0.01 m/s and 0.005 rad/s but drawn with 2.5 x
# those variances, on a path whose body velocities (forward, lateral: holonomic, and turn rate)
# wander as random walks of 0.02 m/s and 0.01 rad/s per 0.05 s step.
POSE_TRUE_FACTOR, TWIST_TRUE_FACTOR = 0.3, 2.5
# The process noise of that motion, per second (what a simulation with known dynamics gives).
TRUE_Q = np.diag([1e-9] * 6 + [0.02**2 / 0.05] * 2 + [1e-9] * 3 + [0.01**2 / 0.05] + [1e-9] * 3)


def _planar_recording(seed: int, duration_s: float = 60.0) -> Recording:
    rng = np.random.default_rng(seed)
    dt = 0.05
    n = int(duration_s / dt)
    v, u, w = np.empty(n), np.empty(n), np.empty(n)
    v[0], u[0], w[0] = 0.5, 0.0, 0.0
    for k in range(1, n):
        v[k] = v[k - 1] + rng.normal(0.0, 0.02)
        u[k] = u[k - 1] + rng.normal(0.0, 0.02)
        w[k] = w[k - 1] + rng.normal(0.0, 0.01)
    yaw = np.cumsum(w) * dt
    x = np.cumsum(v * np.cos(yaw) - u * np.sin(yaw)) * dt
    y = np.cumsum(v * np.sin(yaw) + u * np.cos(yaw)) * dt
    messages: list[tuple[str, object, float]] = []
    reported_pose = np.diag([0.1**2, 0.1**2, 1e6, 1e6, 1e6, 1e6])
    reported_twist = np.diag([0.01**2, 0.01**2, 1e6, 1e6, 1e6, 0.005**2])
    sigma_v, sigma_w = 0.01 * math.sqrt(TWIST_TRUE_FACTOR), 0.005 * math.sqrt(TWIST_TRUE_FACTOR)
    sigma_p = 0.1 * math.sqrt(POSE_TRUE_FACTOR)
    for k in range(1, n):
        t = k * dt
        twist = TwistSample(
            t, "base_link",
            np.array([v[k] + rng.normal(0.0, sigma_v), u[k] + rng.normal(0.0, sigma_v), 0.0]),
            np.array([0.0, 0.0, w[k] + rng.normal(0.0, sigma_w)]), reported_twist,
        )  # fmt: skip
        messages.append(("/twist", twist, t))
        if k % 4 == 0:
            position = np.array([x[k], y[k], 0.0]) + rng.normal(0.0, sigma_p, 3) * [1, 1, 0]
            pose = PoseSample(t, "odom", position, np.array([0.0, 0.0, 0.0, 1.0]), reported_pose)
            messages.append(("/pose", pose, t))
    return Recording(messages, [])


def _planar_config() -> FilterParams:
    pose = [False] * 15
    pose[0] = pose[1] = True
    twist = [False] * 15
    twist[6] = twist[7] = twist[11] = True
    return FilterParams(
        sensors=(
            SensorParams("pose0", "pose", "/pose", tuple(pose)),
            SensorParams("twist0", "twist", "/twist", tuple(twist)),
        ),
        frequency=20.0,
        two_d_mode=True,
        process_noise_covariance=TRUE_Q,
    )


def _local(recording: Recording):
    return lambda configs: [score(recording, c) for c in configs]


def test_recovers_known_measurement_variances_within_25_percent():
    recording = _planar_recording(seed=11)
    base = _planar_config()
    names, theta, before, trace = tune_recording(
        recording, base, _local(recording), 40, process_noise=False
    )
    factors = dict(zip(names, np.exp(theta).tolist(), strict=True))
    assert factors["R:pose0_pose"] == pytest.approx(POSE_TRUE_FACTOR, rel=0.25)
    assert factors["R:twist0_twist"] == pytest.approx(TWIST_TRUE_FACTOR, rel=0.25)
    values = [entry["log_likelihood"] for entry in trace]
    assert values == sorted(values) and values[-1] > before.log_likelihood + 100.0
    tuned = score(recording, configured(base, names, theta))
    for sensor in ("pose0", "twist0"):
        wrong = before.sensors[sensor]["mean_nis"] / before.sensors[sensor]["mean_dof"]
        assert not 0.8 < wrong < 1.25  # the reported covariances are visibly inconsistent
        ratio = tuned.sensors[sensor]["mean_nis"] / tuned.sensors[sensor]["mean_dof"]
        assert 0.85 < ratio < 1.15  # consistent after tuning
        assert tuned.sensors[sensor]["in_band_pct"] > 90.0


def test_tuned_measurement_noise_is_consistent_on_a_run_it_was_not_tuned_on():
    fit, other = _planar_recording(seed=11), _planar_recording(seed=12)
    base = _planar_config()
    names, theta, _, _ = tune_recording(fit, base, _local(fit), 40, process_noise=False)
    check = score(other, configured(base, names, theta))
    for sensor in ("pose0", "twist0"):
        summary = check.sensors[sensor]
        # NIS sum of n χ²(m) draws: mean m, 95 % two-sided band ±1.96 sqrt(2 m / n) around it.
        half = 1.96 * math.sqrt(2.0 * summary["mean_dof"] / summary["n"])
        assert abs(summary["mean_nis"] / summary["mean_dof"] - 1.0) < 3.0 * half
        assert summary["in_band_pct"] > 90.0


def test_compass_search_finds_the_maximum_of_a_quadratic():
    target = np.array([1.3, -2.2, 0.4])

    def many(points):
        return [-float(np.sum((p - target) ** 2)) for p in points]

    theta, trace = compass_search(many, 3, 60, many([np.zeros(3)])[0])
    np.testing.assert_allclose(theta, target, atol=0.05)
    assert trace[0]["round"] == 0 and all(e["tried"] >= 1 for e in trace)


def test_innovation_log_by_hand():
    log = InnovationLog()
    S = np.diag([4.0, 1.0])
    log("odom0_pose", 2.0, S)
    log("odom0_twist", 1e-4, np.array([[1.0]]))
    part = log.parts["odom0_pose"]
    assert part.log_likelihood() == pytest.approx(
        -0.5 * (math.log(4.0) + 2.0 + 2 * math.log(2 * math.pi))
    )
    merged = log.by_sensor()["odom0"]
    assert (merged["n"], merged["mean_dof"]) == (2.0, 1.5)
    # 2.0 is inside χ²(2)'s band, 1e-4 below χ²(1)'s (from 0.00098)
    assert merged["in_band_pct"] == 50.0


def _outputs(tmp_path: Path) -> tuple[Path, Path]:
    return tmp_path / "tuned.yaml", tmp_path / "tuned.report.json"


def test_test2_bag_tuning_and_its_yaml(shared_data, tmp_path):
    folder = shared_data / RL
    params = folder / "test_ekf_localization_node_bag2.yaml"
    out, report_path = _outputs(tmp_path)
    outcome = run_tune(
        TuneRequest([folder / "test2.bag"], params, out, report_path, workers=2, max_rounds=3)
    )
    report = json.loads(report_path.read_text())
    before, after = report["before"]["sensors"], report["after"]["sensors"]
    # Measured on test2.bag with robot_localization's own parameters (not tuned on it):
    assert before["odom0"]["in_band_pct"] == pytest.approx(22.94, abs=0.01)
    assert before["imu0"]["in_band_pct"] == pytest.approx(19.39, abs=0.01)
    for sensor in ("odom0", "imu0"):
        assert after[sensor]["in_band_pct"] > before[sensor]["in_band_pct"] + 20.0
        assert abs(math.log(after[sensor]["mean_nis"] / after[sensor]["mean_dof"])) < abs(
            math.log(before[sensor]["mean_nis"] / before[sensor]["mean_dof"])
        )
    trace = [e["log_likelihood"] for e in report["likelihood_trace"]]
    assert trace == sorted(trace) and trace[-1] == pytest.approx(report["after"]["log_likelihood"])
    # The YAML is robot_localization's with the new Q and scales; fusing it gives the report's NIS.
    tuned = read_rl_params(out)
    assert tuned.warnings == ()
    np.testing.assert_allclose(
        np.diagonal(tuned.process_noise_covariance),
        report["changes"]["process_noise_diagonal"]["after"],
        rtol=1e-5,
    )
    assert tuned.sensors[1].covariance_scale == pytest.approx(
        report["changes"]["covariance_scale"]["imu0"]["after"], rel=1e-5
    )
    fused = run_fuse(FuseRequest([folder / "test2.bag"], out))
    assert fused.innovations["odom0"]["in_band_pct"] == pytest.approx(
        after["odom0"]["in_band_pct"], abs=0.5
    )
    assert outcome.names[0] == "Q:position"


def test_existing_outputs_are_refused_unless_overwrite(shared_data, tmp_path):
    folder = shared_data / RL
    params = folder / "test_ekf_localization_node_bag2.yaml"
    out, report_path = _outputs(tmp_path)
    out.write_text("keep me\n")
    request = TuneRequest([folder / "test2.bag"], params, out, report_path, workers=0)
    with pytest.raises(InputError, match="already exists; pass --overwrite"):
        run_tune(request)
    assert out.read_text() == "keep me\n" and not report_path.exists()
    with pytest.raises(InputError, match="name the same path"):
        run_tune(TuneRequest([folder / "test2.bag"], params, out, out, workers=0, overwrite=True))
