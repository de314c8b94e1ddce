"""``vinenav wheel-odom`` and ``vinenav gnss`` as a user runs them: real logs, bags, exit codes."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from tests.odometry.drive import DATUM, make_drive
from vinenav.cli import app
from vinenav.io.rosbag.read import list_topics, read_samples
from vinenav.io.rosbag.write import BagWriter
from vinenav.io.trajectories import read_tum
from vinenav.types import NavSatFixSample, OdometrySample

runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def short_recording(tmp_path_factory):
    drive = make_drive(np.random.default_rng(5), duration_s=12.0)
    bag = tmp_path_factory.mktemp("cli") / "rec"
    stream = sorted(
        [("/wheel/joint_states", s) for s in drive.joints]
        + [("/imu/data", s) for s in drive.imu]
        + [("/gps/fix", s) for s in drive.fixes],
        key=lambda item: item[1].stamp_s,
    )
    with BagWriter(bag) as writer:
        writer.write_static_transforms(drive.transforms)
        for topic, sample in stream:
            writer.write(topic, sample)
    return drive, bag


def test_gnss_on_the_trimble_log_writes_tum_and_a_replayable_bag(test_data, tmp_path):
    log = test_data / "gnss" / "nmea-rtk.log"
    result = run("gnss", log, "--tum", tmp_path / "g.tum", "--out-bag", tmp_path / "g")
    assert result.exit_code == 0, result.output
    assert "quality 4 (rtk fixed)" in result.output and "104" in result.output
    assert "distance travelled (m)" in result.output and "first fix" in result.output
    assert len(read_tum(tmp_path / "g.tum")) == 122
    types = list_topics(tmp_path / "g")
    assert types == {
        "/gps/fix": "sensor_msgs/msg/NavSatFix",
        "/odometry/gps": "nav_msgs/msg/Odometry",
    }
    samples = [m.sample for m in read_samples(tmp_path / "g")]
    assert sum(isinstance(s, NavSatFixSample) for s in samples) == 122
    assert sum(isinstance(s, OdometrySample) for s in samples) == 122


def test_gnss_on_rtklib_in_utm_and_rejecting_single(test_data):
    result = run("gnss", test_data / "gnss" / "rtklib_demo1_out.pos", "--cartesian", "utm",
                 "--reject-single")  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "3063" in result.output and "1167" in result.output and "rtklib-enu" in result.output


def test_gnss_errors_are_one_line_and_exit_2(test_data, tmp_path):
    phone = test_data / "gnss" / "pixel6.nmea"
    result = run("gnss", phone, "--reject-single")
    assert result.exit_code == 2
    assert "no usable fix among 48 (48 rejected quality)" in result.output
    empty = tmp_path / "empty.nmea"
    empty.write_text("$GPGGA,120004.00,,,,,0,00,99.9,,,,,,*48\n")
    result = run("gnss", empty)
    assert result.exit_code == 2 and "no position fix" in result.output
    assert run("gnss", tmp_path / "missing.nmea").exit_code == 2


def test_gnss_warns_about_a_datum_far_from_the_fixes(test_data):
    result = run("gnss", test_data / "gnss" / "pixel6.nmea", "--datum", *DATUM)
    assert result.exit_code == 0, result.output
    assert "warning" in result.output and "km from the datum" in result.output
    assert "--datum" in result.output


def test_wheel_odom_and_gnss_on_a_recording(short_recording, tmp_path):
    drive, bag = short_recording
    result = run("wheel-odom", bag, "--out-bag", tmp_path / "w", "--tum", tmp_path / "w.tum")
    assert result.exit_code == 0, result.output
    assert "distance travelled (m)" in result.output
    assert len(read_tum(tmp_path / "w.tum")) == len(drive.joints)
    odometry = [m.sample for m in read_samples(tmp_path / "w", ["/odometry/wheel"])]
    assert odometry[-1].position_xyz[0] == pytest.approx(9.2, abs=0.3)  # 0.8 m/s for ~11.5 s
    result = run("gnss", bag, "--datum", *DATUM, "--tum", tmp_path / "g.tum")
    assert result.exit_code == 0, result.output
    g = read_tum(tmp_path / "g.tum")
    assert np.abs(g.positions_xyz[0, :2] - drive.xy[0]).max() < 0.1  # the world is ENU at DATUM
    missing = run("wheel-odom", bag, "--joint-topic", "/nope")
    assert missing.exit_code == 2 and "/nope" in missing.output


def test_commands_are_listed_by_the_real_program():
    proc = subprocess.run([sys.executable, "-m", "vinenav", "--help"], capture_output=True,
                          text=True, timeout=120, check=False)  # fmt: skip
    assert proc.returncode == 0
    assert "wheel-odom" in proc.stdout and "gnss" in proc.stdout
