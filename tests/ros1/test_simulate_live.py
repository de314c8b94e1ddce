"""``vinenav simulate --live``: bad input before ROS starts, and a signal ends a live run as it ends
a recording (a valid, shorter bag; exit 128 + signal; the ROS node gone)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from tests.ros1.harness import free_port, ros_system
from vinenav.io.rosbag.read import bag_time_range, list_topics
from vinenav.stream.pacing import MAX_LEAD_S


def vinenav(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vinenav", *args],
        capture_output=True, text=True, timeout=300, check=False, env=env,
    )  # fmt: skip


def test_no_master_is_one_line_and_no_bag(ros1, tmp_path, monkeypatch):
    uri = f"http://127.0.0.1:{free_port()}"
    monkeypatch.setenv("ROS_MASTER_URI", uri)
    proc = vinenav("simulate", "--live", "--duration", "1", "--no-camera", "--out",
                   str(tmp_path / "RUN"))  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"vinenav: error: no ROS master at {uri}: start roscore, or set ROS_MASTER_URI"
    ]
    assert not (tmp_path / "RUN").exists()


def test_rate_needs_live(tmp_path):
    proc = vinenav("simulate", "--rate", "2", "--out", str(tmp_path / "RUN"))
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "vinenav: error: field 'rate': --rate paces a --live run; add --live"
    ]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_a_paced_live_run_with_a_valid_bag(ros1, tmp_path, sig):
    out = tmp_path / "RUN"
    with ros_system(tmp_path) as ros:
        args = ["simulate", "--live", "--rate", "2", "--no-camera", "--duration", "60"]
        sim = ros.start("sim", [sys.executable, "-m", "vinenav", *args, "--out", str(out)])
        ros.wait_for_publisher("/clock", timeout_s=60)
        advertised = time.monotonic()  # (before the first sample: the pacing's upper bound)
        # The world is built after /clock is advertised (seconds, under load): wait for the run.
        first = ros.start("clock", ["rostopic", "echo", "-n", "1", "/clock"])
        assert first.wait(120) == 0, ros.log("clock")
        time.sleep(2.0)
        code = ros.stop(sim, sig)
        wall_s = time.monotonic() - advertised
        assert code == 128 + sig, ros.log("sim")
        _, _, (publishers, _, _) = ros.master.getSystemState("/test")
        assert not any("/vinenav_sim" in nodes for _, nodes in publishers)
    assert f"interrupted by {sig.name}" in ros.log("sim")
    assert "/imu/data" in list_topics(out)
    start_s, end_s = bag_time_range(out)
    # paced at 2x: never more simulated time than twice the wall time since /clock appeared,
    # and 2 s of wall time after the first sample hold more than 1 s of it
    assert 1.0 < end_s - start_s <= 2.0 * wall_s


def test_a_signal_ends_an_auto_paced_live_run_with_a_valid_bag(ros1, tmp_path):
    out = tmp_path / "RUN"
    with ros_system(tmp_path) as ros:
        args = ["simulate", "--live", "--rate", "auto", "--no-camera", "--duration", "60"]
        sim = ros.start("sim", [sys.executable, "-m", "vinenav", *args, "--out", str(out)])
        ros.wait_for_publisher("/clock", timeout_s=60)
        advertised = time.monotonic()
        time.sleep(3.0)
        code = ros.stop(sim, signal.SIGINT)
        wall_s = time.monotonic() - advertised
        assert code == 128 + signal.SIGINT, ros.log("sim")
        _, _, (publishers, _, _) = ros.master.getSystemState("/test")
        assert not any("/vinenav_sim" in nodes for _, nodes in publishers)
    assert "interrupted by SIGINT" in ros.log("sim")
    start_s, end_s = bag_time_range(out)
    # without the camera the run is faster than real time: published at real time, it is held
    # MAX_LEAD_S ahead of the clock, so its bag ends at most that far past the wall time
    assert 1.0 < end_s - start_s <= wall_s + MAX_LEAD_S


def test_a_rate_that_is_not_a_number_nor_auto_is_one_line(tmp_path):
    proc = vinenav("simulate", "--live", "--rate", "fast", "--out", str(tmp_path / "RUN"))
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "vinenav: error: field 'rate': expected a number >= 0.01 or auto, got 'fast'"
    ]
    assert not (tmp_path / "RUN").exists()
