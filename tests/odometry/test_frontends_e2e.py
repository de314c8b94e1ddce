"""End to end: a synthetic drive recorded as a bag → wheel + GNSS odometry → `vinenav fuse`.

The filter is the thesis' GPS preset (configs/thesis_ekf_gps.yaml): wheel velocities, GNSS
position and IMU orientation. The position error of the fused trajectory against the truth is
printed and bounded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymap3d
import pytest

from tests.odometry.drive import DATUM, make_drive, truth_at
from vinenav.io.rosbag.read import read_samples
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import read_tum
from vinenav.pipeline.frontends import GnssRequest, WheelOdomRequest, run_gnss, run_wheel_odometry
from vinenav.pipeline.fuse import FuseRequest, run_fuse

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    drive = make_drive(np.random.default_rng(7))
    bag = tmp_path_factory.mktemp("e2e") / "rec"
    metadata = dict(
        zip(("datum_lat_deg", "datum_lon_deg", "datum_alt_m"), map(repr, DATUM), strict=True)
    )
    stream = [("/wheel/joint_states", s) for s in drive.joints]
    stream += [("/imu/data", s) for s in drive.imu] + [("/gps/fix", s) for s in drive.fixes]
    stream.sort(key=lambda item: item[1].stamp_s)
    with BagWriter(bag, metadata=metadata) as writer:
        writer.write_static_transforms(drive.transforms)
        for topic, sample in stream:
            writer.write(topic, sample)
    return drive, bag


def test_wheel_and_gnss_front_ends_feed_the_thesis_gps_filter(recording, capsys):
    drive, bag = recording
    folder = bag.parent
    wheel = run_wheel_odometry(
        WheelOdomRequest(bag, out_bag=folder / "wheel", tum_path=folder / "w.tum")
    )
    gnss = run_gnss(GnssRequest(bag, out_bag=folder / "gps", tum_path=folder / "g.tum"))
    assert wheel.published == len(drive.joints)
    assert gnss.published == len(drive.fixes) and gnss.qualities == {4: len(drive.fixes)}
    assert gnss.datum_source == "bag metadata"
    # GNSS odometry is in the simulator's world (ENU at the datum), lever arm removed.
    g = read_tum(folder / "g.tum")
    gnss_err = np.linalg.norm(g.positions_xyz[:, :2] - truth_at(drive, g.stamps_s), axis=1)
    assert np.sqrt(np.mean(gnss_err**2)) < 0.05

    outcome = run_fuse(
        FuseRequest(
            bag_paths=[bag, folder / "wheel", folder / "gps"],
            params_path=REPO / "configs" / "thesis_ekf_gps.yaml",
            tum_path=folder / "fused.tum",
            out_bag=folder / "fused",
        )
    )
    assert outcome.counts["odom0"]["fused"] > 0.9 * len(drive.joints)
    assert outcome.counts["odom1"]["fused"] > 0.9 * len(drive.fixes)
    fused = read_tum(folder / "fused.tum")
    settled = fused.stamps_s > drive.stamps_s[0] + 5.0
    err = np.linalg.norm(
        fused.positions_xyz[settled, :2] - truth_at(drive, fused.stamps_s[settled]), axis=1
    )
    # Wheel odometry alone, in its own frame (origin and x axis = the start pose): drift.
    w = read_tum(folder / "w.tum")
    c, s = np.cos(drive.yaw[0]), np.sin(drive.yaw[0])
    rel = truth_at(drive, w.stamps_s[-1:])[0] - drive.xy[0]
    wheel_end = np.linalg.norm(
        w.positions_xyz[-1, :2] - [c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]]
    )
    with capsys.disabled():
        print(
            "\ne2e thesis GPS filter: position error after 5 s: "
            f"rmse {np.sqrt(np.mean(err**2)):.4f} m,"
            f" max {err.max():.4f} m over {len(err)} states; GNSS odometry rmse "
            f"{np.sqrt(np.mean(gnss_err**2)):.4f} m; wheel odometry alone "
            f"{wheel.distance_m:.1f} m travelled, end error {wheel_end:.2f} m"
        )
    # Fusing wheels and IMU with RTK GNSS must do at least as well as GNSS alone (measured: 0.0295
    # vs 0.0300 m rmse, max 0.066 m).
    assert np.sqrt(np.mean(err**2)) <= np.sqrt(np.mean(gnss_err**2))
    assert err.max() < 0.1

    # The fused poses written back as latitude/longitude (/gps/filtered) land on the truth too.
    back = run_gnss(GnssRequest(bag, out_bag=folder / "filtered", filtered_bag=folder / "fused"))
    assert back.filtered_fixes == outcome.outputs
    filtered = [m.sample for m in read_samples(folder / "filtered", ["/gps/filtered"])]
    late = [s for s in filtered if s.stamp_s > drive.stamps_s[0] + 5.0]
    lat, lon, alt = (np.array([getattr(s, k) for s in late])
                     for k in ("latitude_deg", "longitude_deg", "altitude_m"))  # fmt: skip
    east, north, _ = pymap3d.geodetic2enu(lat, lon, alt, *DATUM)
    truth = truth_at(drive, np.array([s.stamp_s for s in late]))
    assert np.sqrt(np.mean((east - truth[:, 0]) ** 2 + (north - truth[:, 1]) ** 2)) < 0.15


def test_gnss_bag_round_trip_keeps_rtk_quality(recording, tmp_path):
    drive, bag = recording
    out = tmp_path / "gps"
    run_gnss(GnssRequest(bag, out_bag=out))
    odometry = [m.sample for m in read_samples(out, ["/odometry/gps"])]
    assert len(odometry) == len(drive.fixes)
    assert all(s.frame_id == "odom" and s.child_frame_id == "base_link" for s in odometry)
    assert max(np.sqrt(s.pose_cov[0, 0]) for s in odometry) < 0.03
