"""The localizer: queueing, cycles, differential/relative, transforms, history, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vinenav import geometry
from vinenav.filter_params import FilterParams, SensorParams
from vinenav.fusion import model
from vinenav.fusion.localizer import Localizer, LocalizerError
from vinenav.types import ImuSample, OdometrySample, PoseSample, StaticTransform, TwistSample

POSE_XY = (True, True) + (False,) * 13
POSE_XYYAW = (True, True, False, False, False, True) + (False,) * 9
TWIST_VX_VYAW = (False,) * 6 + (True, False, False, False, False, True) + (False,) * 3
IMU_ORIENT = (False,) * 3 + (True,) * 3 + (False,) * 9


def odom(t, x=0.0, y=0.0, yaw=0.0, vx=0.0, wz=0.0, var=0.01, frame="odom", child="base_link"):
    return OdometrySample(
        t,
        frame,
        child,
        np.array([x, y, 0.0]),
        geometry.quat_from_rpy(0, 0, yaw),
        np.diag(np.full(6, var)),
        np.array([vx, 0.0, 0.0]),
        np.array([0.0, 0.0, wz]),
        np.diag(np.full(6, var)),
    )


def imu(t, rpy=(0.0, 0.0, 0.0), frame="base_link", var=1e-4):
    q = geometry.quat_from_rpy(*rpy)
    return ImuSample(
        t,
        frame,
        q,
        np.eye(3) * var,
        np.zeros(3),
        np.eye(3) * var,
        np.array([0.0, 0.0, 9.80665]),
        np.eye(3) * var,
    )


def config(*sensors, **kw):
    kw.setdefault("frequency", 50.0)
    kw.setdefault("initial_estimate_covariance", np.full(15, 1.0))
    return FilterParams(sensors=tuple(sensors), **kw)


def run(loc, stream):
    for name, sample, receive in stream:
        loc.feed(name, sample, receive)
    return loc.finish()


def test_outputs_at_frequency_with_increasing_stamps():
    wheel = SensorParams("odom0", "odom", "/wheel", TWIST_VX_VYAW)
    outs = []
    loc = Localizer(config(wheel), on_output=outs.append)
    run(loc, [("odom0", odom(0.1 * k, vx=1.0), 0.1 * k) for k in range(11)])
    stamps = [o.stamp_s for o in outs]
    assert np.all(np.diff(stamps) > 0)
    assert outs[-1].state[model.X] == pytest.approx(1.0, abs=0.05)
    assert loc.stats["odom0"].fused == 11


def test_measurements_are_fused_in_stamp_order_across_sensors():
    """A message that arrives late but is stamped early is fused before newer queued ones."""
    a = SensorParams("pose0", "pose", "/a", POSE_XY)
    b = SensorParams("pose1", "pose", "/b", POSE_XY)

    def pose(t, x):
        return PoseSample(
            t, "odom", np.array([x, 0.0, 0.0]), np.array([0, 0, 0, 1.0]), np.eye(6) * 0.01
        )

    in_order = Localizer(config(a, b, frequency=10.0))
    out_of_order = Localizer(config(a, b, frequency=10.0))
    run(
        in_order,
        [
            ("pose0", pose(0.00, 0.0), 0.00),
            ("pose1", pose(0.01, 0.1), 0.01),
            ("pose0", pose(0.02, 0.2), 0.02),
        ],
    )
    run(
        out_of_order,
        [
            ("pose0", pose(0.00, 0.0), 0.00),
            ("pose0", pose(0.02, 0.2), 0.015),
            ("pose1", pose(0.01, 0.1), 0.02),
        ],
    )
    np.testing.assert_allclose(in_order.latest.state, out_of_order.latest.state, atol=1e-12)


def test_stale_and_duplicate_stamps_are_dropped_and_counted():
    wheel = SensorParams("odom0", "odom", "/wheel", TWIST_VX_VYAW)
    loc = Localizer(config(wheel))
    run(
        loc,
        [
            ("odom0", odom(1.0), 1.0),
            ("odom0", odom(1.0), 1.01),
            ("odom0", odom(0.5), 1.02),
            ("odom0", odom(1.1), 1.1),
        ],
    )
    st = loc.stats["odom0"]
    assert (st.messages, st.fused, st.duplicate, st.stale) == (4, 2, 1, 1)


def test_bad_covariances_are_counted_and_never_nan():
    wheel = SensorParams("odom0", "odom", "/wheel", TWIST_VX_VYAW)
    loc = Localizer(config(wheel))
    stream = []
    for k, var in enumerate([0.01, math.nan, -0.02, 1e308, math.inf, 0.01]):
        stream.append(("odom0", odom(0.1 * k, vx=1.0, var=var), 0.1 * k))
    outs = []
    loc._on_output = outs.append
    run(loc, stream)
    st = loc.stats["odom0"]
    assert st.dropped_components >= 4 and st.fixed_variances >= 2 and st.skipped == 2
    assert all(np.all(np.isfinite(o.state)) and np.all(np.isfinite(o.covariance)) for o in outs)


def test_nan_values_in_a_message_are_skipped():
    wheel = SensorParams("odom0", "odom", "/wheel", TWIST_VX_VYAW)
    loc = Localizer(config(wheel))
    run(loc, [("odom0", odom(0.0, vx=1.0), 0.0), ("odom0", odom(0.1, vx=math.nan), 0.1)])
    assert loc.stats["odom0"].dropped_components == 1
    assert np.all(np.isfinite(loc.latest.state))


def test_sensor_timeout_predicts_forward():
    wheel = SensorParams("odom0", "odom", "/wheel", TWIST_VX_VYAW)
    loc = Localizer(config(wheel, sensor_timeout=0.1))
    run(loc, [("odom0", odom(0.0, vx=1.0), 0.0)])
    loc.advance(1.0)
    # robot_localization predicts once per timeout: the filter time trails by < sensor_timeout.
    assert 0.88 <= loc.filter.last_time_s < 1.0
    assert loc.filter.state[model.X] == pytest.approx(loc.filter.last_time_s, abs=1e-9)


def test_relative_pose_starts_at_zero():
    gps = SensorParams("odom1", "odom", "/gps", POSE_XY, relative=True)
    loc = Localizer(config(gps))
    run(loc, [("odom1", odom(0.1 * k, x=100.0 + k, y=50.0), 0.1 * k) for k in range(5)])
    assert loc.latest.state[model.X] == pytest.approx(4.0, abs=0.3)
    assert loc.latest.state[model.Y] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("rl_compat", [False, True])
def test_differential_pose_becomes_velocity(rl_compat):
    vo = SensorParams("odom2", "odom", "/vo", POSE_XYYAW, differential=True)
    loc = Localizer(config(vo, rl_differential_covariance=rl_compat))
    # Moving forward at 2 m/s heading +90 deg in the sensor's world: body vx = 2.
    stream = [("odom2", odom(0.1 * k, y=0.2 * k, yaw=math.pi / 2), 0.1 * k) for k in range(30)]
    run(loc, stream)
    x = loc.latest.state
    assert x[model.VX] == pytest.approx(2.0, abs=0.05)
    assert abs(x[model.VY]) < 0.05 and abs(x[model.VYAW]) < 0.05
    assert loc.latest.stamp_s == pytest.approx(2.9)


def test_differential_covariance_conventions():
    from vinenav.fusion.frames import TransformTree
    from vinenav.fusion.localizer import SensorMemory
    from vinenav.fusion.prepare import MeasurementBuilder

    vo = SensorParams("odom2", "odom", "/vo", POSE_XY, differential=True)
    out = {}
    for compat in (False, True):
        builder = MeasurementBuilder(
            config(vo, rl_differential_covariance=compat), TransformTree(), print
        )
        mem = SensorMemory()
        builder.build(vo, odom(1.0, var=0.04), mem, np.zeros(15))
        mem.last_stamp_s = 1.0
        (m,) = builder.build(vo, odom(1.5, x=1.0, var=0.04), mem, np.zeros(15))
        out[compat] = m
    np.testing.assert_allclose(out[False].values, [2.0, 0.0])
    np.testing.assert_allclose(np.diag(out[False].covariance), [0.08 / 0.25] * 2)
    np.testing.assert_allclose(np.diag(out[True].covariance), [0.08 * 0.5] * 2)


def test_rotated_imu_mounting_gives_the_base_orientation():
    """An IMU mounted yawed by 90 deg reports its own orientation; the base's is recovered."""
    sensor = SensorParams("imu0", "imu", "/imu", IMU_ORIENT)
    mount = StaticTransform(
        "base_link", "imu_link", np.zeros(3), geometry.quat_from_rpy(0, 0, math.pi / 2)
    )
    loc = Localizer(config(sensor), transforms=[mount])
    base_rpy = (0.1, -0.05, 0.4)
    R_imu = geometry.rotation_from_rpy(*base_rpy) @ geometry.rotation_from_rpy(0, 0, math.pi / 2)
    imu_rpy = geometry.rpy_from_rotation(R_imu)
    run(loc, [("imu0", imu(0.01 * k, imu_rpy, frame="imu_link"), 0.01 * k) for k in range(5)])
    np.testing.assert_allclose(loc.latest.state[3:6], base_rpy, atol=1e-6)
    assert loc.warnings == []


def test_missing_transform_warns_and_assumes_identity():
    sensor = SensorParams("imu0", "imu", "/imu", IMU_ORIENT)
    loc = Localizer(config(sensor))
    run(
        loc,
        [("imu0", imu(0.01 * k, (0.0, 0.0, 0.3), frame="imu_link"), 0.01 * k) for k in range(3)],
    )
    assert len(loc.warnings) == 1 and "imu_link" in loc.warnings[0]
    assert loc.latest.state[model.YAW] == pytest.approx(0.3, abs=1e-6)


def test_twist_from_offset_sensor_removes_lever_arm():
    twist = SensorParams("twist0", "twist", "/tw", (False,) * 6 + (True,) * 6 + (False,) * 3)
    mount = StaticTransform(
        "base_link", "sensor", np.array([0.0, 1.0, 0.0]), np.array([0, 0, 0, 1.0])
    )
    loc = Localizer(config(twist), transforms=[mount])
    # Base turning at 1 rad/s in place: the sensor 1 m to the left moves backwards at 1 m/s.
    for k in range(40):
        s = TwistSample(
            0.02 * k, "sensor", np.array([-1.0, 0, 0]), np.array([0, 0, 1.0]), np.eye(6) * 1e-4
        )
        loc.feed("twist0", s, 0.02 * k)
    loc.finish()
    assert loc.latest.state[model.VX] == pytest.approx(0.0, abs=0.05)
    assert loc.latest.state[model.VYAW] == pytest.approx(1.0, abs=1e-3)


def test_two_d_mode_forces_planar_states():
    sensor = SensorParams("imu0", "imu", "/imu", IMU_ORIENT)
    loc = Localizer(config(sensor, two_d_mode=True))
    run(loc, [("imu0", imu(0.01 * k, (0.3, 0.2, 0.1)), 0.01 * k) for k in range(5)])
    x = loc.latest.state
    assert abs(x[model.ROLL]) < 1e-3 and abs(x[model.PITCH]) < 1e-3
    assert x[model.YAW] == pytest.approx(0.1, abs=1e-6)


def test_smooth_lagged_data_replays_to_the_in_order_result():
    a = SensorParams("odom0", "odom", "/wheel", TWIST_VX_VYAW)
    b = SensorParams("odom1", "odom", "/gps", POSE_XY)
    kw = {
        "smooth_lagged_data": True,
        "history_length": 2.0,
        "frequency": 20.0,
        "sensor_timeout": 10.0,
    }
    wheel = [("odom0", odom(0.05 * k, vx=1.0), 0.05 * k) for k in range(40)]
    gps = [("odom1", odom(0.5 * k + 0.025, x=0.5 * k + 0.1, var=0.05), None) for k in range(4)]
    ordered = sorted(wheel + [(n, s, s.stamp_s) for n, s, _ in gps], key=lambda e: e[1].stamp_s)
    lagged = sorted(wheel + [(n, s, s.stamp_s + 0.3) for n, s, _ in gps], key=lambda e: e[2])
    ref = Localizer(config(a, b, **kw))
    run(ref, ordered)
    late = Localizer(config(a, b, **kw))
    run(late, lagged)
    np.testing.assert_allclose(late.latest.state, ref.latest.state, atol=1e-9)
    assert late.stats["odom0"].replayed > 0
    # Without smoothing, the late fixes are fused without prediction: a different answer.
    plain = Localizer(config(a, b, frequency=20.0))
    run(plain, lagged)
    assert plain.stats["odom1"].late > 0


def test_wrong_sensor_or_sample_type_raises():
    loc = Localizer(config(SensorParams("odom0", "odom", "/wheel", TWIST_VX_VYAW)))
    with pytest.raises(LocalizerError):
        loc.feed("imu9", odom(0.0))
    with pytest.raises(LocalizerError):
        loc.feed("odom0", imu(0.0))


def test_innovation_statistics_of_a_consistent_filter_match_chi_square():
    """A 1-D random walk measured with the noise the filter is told: mean NIS ≈ 1, ~95 % in band."""
    import numpy as np

    from vinenav.fusion.ekf import Ekf
    from vinenav.fusion.filter import Measurement
    from vinenav.fusion.localizer import InnovationStats

    rng = np.random.default_rng(5)
    q = np.zeros((15, 15))
    q[0, 0] = 0.01  # per second
    ekf = Ekf(process_noise=q, initial_covariance=np.eye(15))
    stats = InnovationStats()
    x_true, r = 0.0, 0.04
    for k in range(4000):
        x_true += rng.normal(0.0, np.sqrt(0.01 * 0.1))
        z = np.array([x_true + rng.normal(0.0, np.sqrt(r))])
        meas = Measurement(0.1 * k, np.array([0]), z, np.array([[r]]))
        if ekf.process_measurement(meas) == "fused":
            stats.add(ekf.last_nis, 1)
    summary = stats.summary()
    assert summary["n"] > 3900
    assert abs(summary["mean_nis"] - 1.0) < 0.1
    assert 93.0 < summary["in_band_pct"] < 97.0


@pytest.mark.parametrize(("xz", "named"), [(0.0, 0), (1e-8, 0), (2e-4, 1)])
def test_a_correlation_with_a_planar_constraint_is_named_once(xz, named):
    """two_d_mode replaces z's variance by 1e-6 and keeps its correlations (as robot_localization
    does): with x 1e-3, an x-z correlation of 2e-4 leaves an indefinite covariance (1e-3 * 1e-6 <
    (2e-4)²), one of 1e-8 does not."""
    sensor = SensorParams("pose0", "pose", "/gps", POSE_XY)
    loc = Localizer(config(sensor, two_d_mode=True))
    cov = np.diag([1e-3, 1e-3, 4e-3, 1e6, 1e6, 1e6])
    cov[0, 2] = cov[2, 0] = xz
    samples = [
        PoseSample(0.1 * k, "odom", np.array([0.1 * k, 0.0, 0.0]), np.array([0, 0, 0, 1.0]), cov)
        for k in range(5)
    ]
    run(loc, [("pose0", s, s.stamp_s) for s in samples])
    said = [w for w in loc.warnings if "pose0 (/gps)" in w and "indefinite" in w]
    assert len(said) == named, loc.warnings
