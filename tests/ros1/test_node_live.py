"""``vinenav node`` against live peers: bad input is logged once per kind, counted in
/diagnostics and never stops the output; SIGINT and SIGTERM end the node cleanly (exit 0)."""

from __future__ import annotations

import json
import signal
import subprocess

import pytest
import yaml

from tests.ros1.harness import ros_system, vinenav_node_args

PEER = __file__.replace("test_node_live.py", "bad_input_peer.py")
PARAMS = {
    "frequency": 30.0,
    "world_frame": "odom",
    "odom0": "/odom",
    "odom0_config": [False] * 6 + [True, True, False, False, False, True] + [False] * 3,
    "imu0": "/imu",
    "imu0_config": [False] * 5 + [True] + [False] * 5 + [True] + [False] * 3,
}


def test_bad_input_is_logged_once_counted_and_the_output_goes_on(ros1, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(PARAMS))
    with ros_system(tmp_path) as ros:
        node = ros.start("vinenav", vinenav_node_args("--params", str(params)))
        ros.wait_for_subscriber("/imu", "/vinenav_node")
        peer = ros.start("peer", ["/usr/bin/python3", PEER])
        assert peer.wait(60) == 0, ros.log("peer")
        report = json.loads(ros.log("peer").strip().splitlines()[-1])
        assert node.poll() is None, ros.log("vinenav")
        assert ros.stop(node, signal.SIGINT) == 0, ros.log("vinenav")
        log = ros.log("vinenav")
    received, diagnostics = report["received"], report["diagnostics"]
    assert received["all"] > 60
    assert received["after_imu_stopped"] > 20  # the output goes on without the IMU
    odom, imu = diagnostics["odom0"], diagnostics["imu0"]
    assert odom["nan_covariance"] == "1"
    assert odom["stamp_backwards"] == "1"
    assert imu["leading_slash_frame"] == "1"
    assert imu["stopped"] == "1"
    assert int(imu["fused"]) > 50 and int(odom["fused"]) > 150
    for kind in ("nan_covariance", "stamp_backwards", "leading_slash_frame", "stopped"):
        # logged once per kind (and sensor)
        lines = [
            line for line in log.splitlines() if "said once" in line and kind_text(kind) in line
        ]
        assert len(lines) == 1, (kind, log)


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_signals_stop_the_node_through_rospy_with_exit_0(ros1, tmp_path, stop_signal):
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(PARAMS))
    with ros_system(tmp_path) as ros:
        node = ros.start("vinenav", vinenav_node_args("--params", str(params)))
        ros.wait_for_subscriber("/imu", "/vinenav_node")
        assert ros.stop(node, stop_signal) == 0, ros.log("vinenav")
        assert f"stopped (signal-{int(stop_signal)})" in ros.log("vinenav")
        # nothing of the node's session is left running
        left = subprocess.run(["pgrep", "-s", str(node.pid)], capture_output=True, text=True)
        assert left.stdout == ""


def kind_text(kind: str) -> str:
    return {
        "nan_covariance": "covariance holds NaN",
        "stamp_backwards": "not newer than the previous",
        "leading_slash_frame": "starts with '/'",
        "stopped": "no message for",
    }[kind]


@pytest.mark.parametrize(
    ("env", "args", "name", "published", "subscribed"),
    [
        ({"ROS_NAMESPACE": "robot1"}, [], "/robot1/vinenav_node", "/robot1/odometry/filtered",
         "/robot1/set_pose"),
        ({}, ["__ns:=r2", "__name:=loc"], "/r2/loc", "/r2/odometry/filtered", "/r2/set_pose"),
        ({}, ["odometry/filtered:=/fused"], "/vinenav_node", "/fused", "/set_pose"),
    ],
)  # fmt: skip
def test_namespace_and_remapping_apply_to_the_relative_names(
    ros1, tmp_path, env, args, name, published, subscribed
):
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(PARAMS))
    with ros_system(tmp_path) as ros:
        node = ros.start("vinenav", vinenav_node_args("--params", str(params), *args), env=env)
        ros.wait_for_publisher(published)
        for topic in (subscribed, "/odom", "/imu", "/tf_static"):  # absolute names stay
            ros.wait_for_subscriber(topic, name)
        assert ros.stop(node, signal.SIGTERM) == 0, ros.log("vinenav")
