"""GNSS → world odometry with navsat_transform semantics: datum, heading, lever arm, rejection."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.odometry.drive import DATUM, LEVER_ARM, make_drive, positions, truth_at
from vinenav.errors import InputError
from vinenav.odometry.config_files import read_navsat_config
from vinenav.odometry.geodesy import geodetic_from_enu
from vinenav.odometry.gnss import NavsatConfig, NavsatTransform
from vinenav.types import ImuSample, NavSatFixSample

ENU_POINTS = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 25.0, 1.0], [-300.0, 180.0, -2.0]])


def fix_at(east, north, up, t=0.0, quality=4, cov=None, cov_type=2, status=2, frame="gps"):
    lat, lon, alt = geodetic_from_enu(east, north, up, DATUM)
    cov = np.diag([1e-4, 1e-4, 4e-4]) if cov is None else cov
    return NavSatFixSample(t, frame, float(lat), float(lon), float(alt), status, cov, cov_type,
                           quality)  # fmt: skip


def imu_with_yaw(yaw, t=0.0, frame="imu_link"):
    q = Rotation.from_euler("z", yaw).as_quat()
    return ImuSample(t, frame, q, np.eye(3) * 1e-4, np.zeros(3), np.eye(3), np.zeros(3), np.eye(3))


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_manual_datum_puts_fixes_in_the_datum_frame(yaw):
    navsat = NavsatTransform(NavsatConfig(datum=DATUM, datum_yaw_rad=yaw))
    R = Rotation.from_euler("z", -yaw)
    for t, p in enumerate(ENU_POINTS):
        out = navsat.update(fix_at(*p, t=t))
        np.testing.assert_allclose(out.position_xyz, R.apply(p), atol=1e-6)
        assert out.frame_id == "odom" and out.child_frame_id == "base_link"
        np.testing.assert_allclose(out.quat_xyzw, [0, 0, 0, 1])


def test_utm_world_matches_enu_up_to_the_grid_scale():
    navsat = NavsatTransform(NavsatConfig(datum=DATUM, cartesian="utm"))
    got = np.array(
        [navsat.update(fix_at(*p, t=t)).position_xyz for t, p in enumerate(ENU_POINTS[1:])]
    )
    ref = ENU_POINTS[1:]
    ratio = np.linalg.norm(got[:, :2], axis=1) / np.linalg.norm(ref[:, :2], axis=1)
    np.testing.assert_allclose(ratio, ratio[0], atol=2e-6)  # one scale factor k near the datum
    assert 0.9996 < ratio[0] < 1.001
    bearing = np.arctan2(got[:, 1], got[:, 0]) - np.arctan2(ref[:, 1], ref[:, 0])
    np.testing.assert_allclose(bearing, 0.0, atol=2e-5)  # the convergence is compensated


@pytest.mark.parametrize(("cartesian", "tolerance_m"), [("local", 0.01), ("utm", 0.02)])
def test_first_fix_datum_with_imu_heading_and_lever_arm_gives_base_link_in_enu(
    cartesian, tolerance_m
):
    drive = make_drive(np.random.default_rng(1), duration_s=30.0, imu_yaw_sigma_rad=0.0,
                       gnss_sigma_m=0.0)  # fmt: skip
    navsat = NavsatTransform(NavsatConfig(cartesian=cartesian), drive.transforms)
    out = []
    stream = sorted(drive.imu + drive.fixes, key=lambda s: s.stamp_s)
    for s in stream:
        if isinstance(s, ImuSample):
            navsat.feed_imu(s)
        else:
            result = navsat.update(s)
            if result is not None:
                out.append(result)
    assert navsat.counts["used"] == len(out) == len(drive.fixes)
    got = positions(out)[:, :2]
    want = truth_at(drive, np.array([s.stamp_s for s in out])) - drive.xy[0]
    # The IMU sample at a fix stamp is the true heading: exact up to the 10 ms IMU period
    # (UTM: also the grid scale, k ≈ 0.9997 here, over the ~25 m of the drive).
    assert np.abs(got - want).max() < tolerance_m
    assert np.abs(got[0]).max() < 1e-9


def test_declination_and_yaw_offset_turn_the_world_frame():
    decl, offset = 0.1, 0.05
    config = NavsatConfig(magnetic_declination_radians=decl, yaw_offset=offset)
    navsat = NavsatTransform(config)
    navsat.feed_imu(imu_with_yaw(0.4))
    assert navsat.update(fix_at(0.0, 0.0, 0.0)) is not None
    out = navsat.update(fix_at(10.0, 0.0, 0.0, t=1.0))
    np.testing.assert_allclose(
        out.position_xyz, Rotation.from_euler("z", -(decl + offset)).apply([10, 0, 0]), atol=1e-6
    )


def test_waiting_for_the_imu_and_bad_fixes_are_counted():
    navsat = NavsatTransform(NavsatConfig(rejected_qualities=(1,)))
    assert navsat.update(fix_at(0, 0, 0)) is None
    assert navsat.counts["waiting_for_imu"] == 1
    navsat.feed_imu(imu_with_yaw(0.0))
    bad = [
        fix_at(0, 0, 0, status=-1, quality=0),
        dataclasses.replace(fix_at(0, 0, 0), latitude_deg=math.nan),
        dataclasses.replace(fix_at(0, 0, 0), altitude_m=math.nan),
        dataclasses.replace(fix_at(0, 0, 0), latitude_deg=91.0),
        dataclasses.replace(fix_at(0, 0, 0), longitude_deg=-181.0),
        fix_at(0, 0, 0, quality=1, status=0),
    ]
    assert all(navsat.update(f) is None for f in bad)
    assert dict(navsat.counts) == {"waiting_for_imu": 1, "no_fix": 1, "nan": 2,
                                   "out_of_range": 2, "rejected_quality": 1}  # fmt: skip
    assert navsat.datum is None
    assert navsat.update(fix_at(0, 0, 0)) is not None
    assert navsat.qualities == {4: 1}
    assert navsat.update(fix_at(1, 0, 0)) is None  # same stamp as the last used fix
    assert navsat.counts["stale_stamp"] == 1


def test_covariance_is_rotated_scaled_by_quality_and_filled_when_unknown():
    cov = np.diag([4.0, 1.0, 9.0])
    config = NavsatConfig(datum=DATUM, datum_yaw_rad=math.pi / 2, quality_scale={5: 10.0})
    navsat = NavsatTransform(config)
    out = navsat.update(fix_at(1.0, 2.0, 0.0, cov=cov, quality=4))
    np.testing.assert_allclose(np.diag(out.pose_cov)[:3], [1.0, 4.0, 9.0], atol=1e-12)
    floated = navsat.update(fix_at(1.0, 2.0, 0.0, t=1.0, cov=cov, quality=5))
    np.testing.assert_allclose(np.diag(floated.pose_cov)[:3], [10.0, 40.0, 90.0], atol=1e-10)
    unknown = navsat.update(
        fix_at(1.0, 2.0, 0.0, t=2.0, cov=np.zeros((3, 3)), cov_type=0, quality=4)
    )
    np.testing.assert_allclose(np.diag(unknown.pose_cov)[:3], [4e-4, 4e-4, 16e-4], atol=1e-12)
    assert np.all(np.diag(out.pose_cov)[3:] >= 1e6)


def test_zero_altitude_and_far_datum_warning():
    navsat = NavsatTransform(NavsatConfig(datum=(38.2, 23.9, 0.0), zero_altitude=True))
    out = navsat.update(fix_at(0.0, 0.0, 30.0))
    assert out.position_xyz[2] == 0.0
    assert any("km from the datum" in w for w in navsat.warnings)
    near = NavsatTransform(NavsatConfig(datum=DATUM))
    near.update(fix_at(100.0, 0.0, 0.0))
    assert near.warnings == []


@pytest.mark.parametrize("cartesian", ["local", "utm"])
def test_world_to_latitude_longitude_inverts_the_conversion(cartesian):
    navsat = NavsatTransform(NavsatConfig(datum=DATUM, datum_yaw_rad=0.4, cartesian=cartesian))
    for t, p in enumerate(ENU_POINTS):
        cov = np.array([[4.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 9.0]])
        fix = fix_at(*p, t=t, cov=cov)
        back = navsat.fix_from_world(navsat.update(fix))
        assert back.latitude_deg == pytest.approx(fix.latitude_deg, abs=1e-10)
        assert back.longitude_deg == pytest.approx(fix.longitude_deg, abs=1e-10)
        assert back.altitude_m == pytest.approx(fix.altitude_m, abs=1e-4)
        np.testing.assert_allclose(back.position_cov, fix.position_cov, atol=1e-9)
    with pytest.raises(InputError, match="no datum"):
        NavsatTransform().fix_from_world(navsat.update(fix_at(0, 0, 0, t=10.0)))


def test_navsat_transform_yaml_of_robot_localization_is_read(test_data, tmp_path):
    config = read_navsat_config(test_data / "robot_localization" / "navsat_transform.yaml")
    assert config.datum is None  # wait_for_datum is false there
    assert config.magnetic_declination_radians == 0.0 and not config.zero_altitude
    manual = tmp_path / "n.yaml"
    manual.write_text(
        "navsat:\n  ros__parameters:\n    wait_for_datum: true\n"
        "    datum: [55.944904, -3.186693, 0.5]\n    use_local_cartesian: false\n"
    )
    config = read_navsat_config(manual)
    assert config.datum == (55.944904, -3.186693, 0.0) and config.datum_yaw_rad == 0.5
    assert config.cartesian == "utm"
    bad = tmp_path / "bad.yaml"
    bad.write_text("magnetic_declination: 0.1\n")
    with pytest.raises(InputError, match="magnetic_declination"):
        read_navsat_config(bad)


def test_antenna_lever_arm_is_removed_with_the_robot_heading():
    transforms = make_drive(np.random.default_rng(0), duration_s=1.0).transforms
    navsat = NavsatTransform(NavsatConfig(datum=DATUM), transforms)
    navsat.feed_imu(imu_with_yaw(math.pi / 2))
    antenna = np.array([5.0, 5.0, 0.0]) + Rotation.from_euler("z", math.pi / 2).apply(LEVER_ARM)
    out = navsat.update(fix_at(*antenna, frame="gps_link"))
    np.testing.assert_allclose(out.position_xyz, [5.0, 5.0, 0.0], atol=1e-6)


def test_orientation_uncertainty_reaches_the_position_through_the_lever_arm():
    """The added covariance equals the scatter of the removed offset ``R Exp(δθ) l`` when the
    orientation error ``δθ`` (about base_link's axes) has the IMU's reported covariance, but for
    the correlation of the horizontal and the vertical parts, which is folded into the diagonal
    (a two_d_mode filter would make it indefinite); a huge or malformed orientation covariance
    stays bounded and positive."""
    transforms = make_drive(np.random.default_rng(0), duration_s=1.0).transforms
    orientation_cov = np.array([[1e-4, 2e-5, 0.0], [2e-5, 4e-4, 0.0], [0.0, 0.0, 1.2e-3]])
    imu = dataclasses.replace(imu_with_yaw(0.7), orientation_cov=orientation_cov)
    fix = fix_at(3.0, -2.0, 0.0, frame="gps_link")
    outs = {}
    for flag in (True, False):
        navsat = NavsatTransform(NavsatConfig(datum=DATUM, lever_arm_covariance=flag), transforms)
        navsat.feed_imu(imu)
        outs[flag] = navsat.update(fix)
    added = outs[True].pose_cov[:3, :3] - outs[False].pose_cov[:3, :3]
    errors = np.random.default_rng(1).multivariate_normal(np.zeros(3), orientation_cov, 200_000)
    R = Rotation.from_euler("z", 0.7)
    offsets = (R * Rotation.from_rotvec(errors)).apply(LEVER_ARM)
    scatter = np.cov(offsets.T)
    assert abs(scatter[0, 2]) > 1e-6  # there is an x-z correlation to fold
    for i in (0, 1):
        scatter[[i, 2], [i, 2]] += abs(scatter[i, 2])
        scatter[i, 2] = scatter[2, i] = 0.0
    np.testing.assert_allclose(added, scatter, rtol=0.02, atol=1e-7)  # sampling: 0.3 %
    assert np.linalg.eigvalsh(added - np.cov(offsets.T)).min() > -1e-7  # an upper bound
    for bad in (
        np.diag([1e-4, 1e-4, 1e6]),
        np.array([[1e-4, -1.0, 0], [-1.0, 1e-4, 0], [0, 0, 1e-4]]),
    ):
        navsat = NavsatTransform(NavsatConfig(datum=DATUM), transforms)
        navsat.feed_imu(dataclasses.replace(imu, orientation_cov=bad))
        extra = navsat.update(fix).pose_cov[:3, :3] - outs[False].pose_cov[:3, :3]
        values = np.linalg.eigvalsh(extra)
        assert values.min() > -1e-12 and values.max() <= 2.0 * LEVER_ARM @ LEVER_ARM, bad
    assert added[0, 0] > 1e-5 and np.allclose(outs[True].position_xyz, outs[False].position_xyz)
    no_cov = dataclasses.replace(imu, orientation_cov=np.zeros((3, 3)))  # ROS: unknown
    navsat = NavsatTransform(NavsatConfig(datum=DATUM), transforms)
    navsat.feed_imu(no_cov)
    np.testing.assert_array_equal(navsat.update(fix).pose_cov, outs[False].pose_cov)
