"""``vinenav node --vo-params``: the visual odometry live on ROS 1, against ``vinenav vo`` offline.

A roscore on its own port under ``/use_sim_time``; the node runs the thesis' VO filter
(``configs/thesis_ekf_vo.yaml``: wheel odometry, ``/odometry/vo``, the IMU) with its wheel and
visual odometry in the same process; ``rosbag record`` keeps what it publishes. The RGB-D frames
come from ``vinenav simulate --live --rate auto`` (the camera renders at a fraction of real time
on 2 cores: the run publishes at the pace it keeps, /clock advancing evenly) and, at real time
(15 fps), from a replay of a simulated recording by the same publisher (``replay_peer.py``).
The odometry the node publishes is compared with ``vinenav vo`` on the simulator's own bag: the
same frames, so the same numbers.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from tests.conftest import REPO_ROOT
from tests.ros1.harness import RosSystem, ros_system, vinenav_node_args
from vinenav.io.rosbag.read import read_samples
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.pipeline.vo import VoRequest, run_vo
from vinenav.recording import SIM_TOPICS, VO_ODOM_TOPIC

CONFIGS = REPO_ROOT / "configs"
DURATION_S = 3.0
REPLAY_PEER = Path(__file__).with_name("replay_peer.py")
BAD_PEER = Path(__file__).with_name("bad_rgbd_peer.py")
LIVE_VS_OFFLINE = 1e-9
"""Largest difference of any field of the live odometry/vo from vinenav vo's on the same stamps
(m, rad, m², m/s...): the same tracker on the same frames (measured: 0, bit for bit, in every
run without a dropped frame: 2 of each test)."""
FIELDS = ("position_xyz", "quat_xyzw", "pose_cov", "linear_velocity", "angular_velocity",
          "twist_cov")  # fmt: skip
RECORD = ["/usr/lib/rosbag/record"]


def last_diagnostics(bag: Path) -> dict[str, dict[str, str]]:
    last: dict[str, dict[str, str]] = {}
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/diagnostics"]
        for conn, _, raw in reader.messages(connections=conns):
            for status in reader.deserialize(raw, conn.msgtype).status:
                last[status.name] = {kv.key: kv.value for kv in status.values}
    return last


def run_live(ros: RosSystem, tmp_path: Path, publisher: list[str]) -> tuple[Path, str]:
    """The node and a recorder, fed by ``publisher`` until it ends; the recording and the log."""
    ros.set_param("/use_sim_time", True)
    node = ros.start("vinenav", vinenav_node_args(
        "--params", str(CONFIGS / "thesis_ekf_vo.yaml"),
        "--wheel-params", str(CONFIGS / "husky_wheel.yaml"),
        "--vo-params", str(CONFIGS / "husky_vo.yaml")))  # fmt: skip
    live = tmp_path / "live.bag"
    record = [*RECORD, "-O", str(live), "__name:=live_record", VO_ODOM_TOPIC,
              "/odometry/filtered", "/odometry/wheel", "/diagnostics"]  # fmt: skip
    recorder = ros.start("record", record)
    ros.wait_for_subscriber(SIM_TOPICS.colour, "/vinenav_node", timeout_s=120)
    ros.wait_for_subscriber(VO_ODOM_TOPIC, "/live_record")
    feeder = ros.start("publisher", publisher)
    assert feeder.wait(900) == 0, ros.log("publisher")
    time.sleep(1.5)  # (wall time for the last frames' odometry to reach the recorder)
    assert node.poll() is None, ros.log("vinenav")
    assert ros.stop(recorder) == 0 or live.exists()
    assert ros.stop(node, signal.SIGINT) == 0, ros.log("vinenav")
    return live, ros.log("vinenav")


def compare_with_offline(live: Path, sim: Path) -> tuple[int, float]:
    """Messages of the node's odometry/vo and their largest difference from vinenav vo's."""
    offline = {o.stamp_s: o for o in run_vo(VoRequest(sim)).odometry}
    received = [m.sample for m in read_samples(live, [VO_ODOM_TOPIC])]
    worst = 0.0
    for sample in received:
        expected = offline[sample.stamp_s]  # (every stamp is one of the bag's frames)
        assert (sample.frame_id, sample.child_frame_id) == ("odom", "base_link")
        for name in FIELDS:
            diff = np.abs(np.asarray(getattr(sample, name)) - getattr(expected, name))
            worst = max(worst, float(diff.max()))
    print(f"odometry/vo: {len(received)} of {len(offline)} frames, max |live - offline| {worst}")
    return len(received), worst


def check_filter_and_counts(live: Path, frames: int) -> dict[str, str]:
    filtered = list(read_samples(live, ["/odometry/filtered"]))
    assert len(filtered) >= 0.8 * 30 * DURATION_S  # the filter at 30 Hz of simulated time
    last = last_diagnostics(live)
    vo, vo_sensor = last["/vinenav_node: visual odometry"], last["/vinenav_node: odom1"]
    assert int(vo_sensor["fused"]) >= 0.8 * 15 * (DURATION_S - 1.0)  # the filter used odometry/vo
    assert vo["dropped"] == "0" and vo["size_mismatch"] == "0" and vo["bad_camera_info"] == "0"
    assert int(vo["sent"]) >= frames - 15  # (the last report: up to a second before the end)
    print(f"visual odometry diagnostics: {vo}")
    return vo


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulated recording with the camera, made beforehand (for the real-time replay)."""
    bag = tmp_path_factory.mktemp("sim") / "straight"
    run_simulate(SimulateRequest(out=bag, preset="thesis_straight", duration_s=DURATION_S,
                                 camera=True))  # fmt: skip
    return bag


def test_simulate_live_with_the_camera_feeds_the_nodes_visual_odometry(ros1, tmp_path):
    sim = tmp_path / "sim"
    simulate = [sys.executable, "-m", "vinenav", "simulate", "--live", "--rate", "auto",
                "--preset", "thesis_straight", "--duration", str(DURATION_S),
                "--out", str(sim)]  # fmt: skip
    with ros_system(tmp_path) as ros:
        live, log = run_live(ros, tmp_path, simulate)
    frames = len(list(read_samples(sim, [SIM_TOPICS.colour])))
    count, worst = compare_with_offline(live, sim)
    assert count == frames >= 15 * DURATION_S - 1  # every frame tracked (none dropped)
    assert worst <= LIVE_VS_OFFLINE
    # (at a fixed rate the renderer would make the clock advance in bursts, and rospy's timer
    # tick once per burst: about 8 states a simulated second, not 30; --rate auto keeps it even)
    check_filter_and_counts(live, frames)
    assert "said once" not in log, log


def test_at_real_time_the_worker_keeps_up_with_15_fps(ros1, tmp_path, recorded):
    replay = [sys.executable, str(REPLAY_PEER), str(recorded), "1"]
    with ros_system(tmp_path) as ros:
        live, _ = run_live(ros, tmp_path, replay)
        report = json.loads(ros.log("publisher").strip().splitlines()[-1])
    print(f"replay: {report}")
    assert report["lag_s"] < 0.1  # (it did go out at real time)
    frames = len(list(read_samples(recorded, [SIM_TOPICS.colour])))
    count, worst = compare_with_offline(live, recorded)
    assert count == frames
    assert worst <= LIVE_VS_OFFLINE
    vo = check_filter_and_counts(live, frames)
    assert float(vo["worker_ms_median"]) < 1000.0 / 15.0


def test_bad_camera_input_is_logged_once_counted_and_the_node_goes_on(ros1, tmp_path):
    with ros_system(tmp_path) as ros:
        node = ros.start("vinenav", vinenav_node_args(
            "--params", str(CONFIGS / "thesis_ekf_vo.yaml"),
            "--vo-params", str(CONFIGS / "husky_vo.yaml")))  # fmt: skip
        ros.wait_for_subscriber(SIM_TOPICS.colour, "/vinenav_node", timeout_s=120)
        peer = ros.start("peer", ["/usr/bin/python3", str(BAD_PEER)])
        assert peer.wait(120) == 0, ros.log("peer")
        report = json.loads(ros.log("peer").strip().splitlines()[-1])
        assert node.poll() is None, ros.log("vinenav")
        assert ros.stop(node, signal.SIGINT) == 0, ros.log("vinenav")
        log = ros.log("vinenav")
        # the worker (and multiprocessing's resource tracker, which ends when it sees its parent
        # gone: a moment later) ended with the node: nothing of its session is left
        deadline = time.monotonic() + 5.0
        while True:
            left = subprocess.run(["pgrep", "-s", str(node.pid)], capture_output=True, text=True)
            if left.stdout == "" or time.monotonic() > deadline:
                break
            time.sleep(0.1)
        assert left.stdout == "", subprocess.run(
            ["ps", "-o", "pid,etime,cmd", "-s", str(node.pid)], capture_output=True, text=True
        )
    vo = report["diagnostics"]
    print(f"visual odometry diagnostics: {vo}")
    assert int(vo["bad_camera_info"]) >= 5 and int(vo["size_mismatch"]) >= 5
    assert int(vo["bad_image"]) >= 1
    assert int(vo["tracked"]) >= 5 and int(vo["published"]) == int(vo["tracked"])  # goes on
    assert report["odometry"] >= 5
    for text in ("CameraInfo is not usable", "differ in size", "cannot be read"):
        lines = [line for line in log.splitlines() if text in line]
        assert len(lines) == 1, (text, log)
