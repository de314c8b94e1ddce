"""``vinenav node`` against live peers: bad input is logged once per kind, counted in
/diagnostics and never stops the output; SIGINT, SIGTERM and SIGHUP end the node cleanly at any
moment (exit 0 once it has started, 128 + signal during start-up)."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time

import numpy as np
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


STARTED = "publishing /odometry/filtered"
"""What the node logs once it has started (subscribed and advertised)."""
WINDOW_PEER = __file__.replace("test_node_live.py", "signal_window_peer.py")


def assert_ended_cleanly(ros, name: str, proc: subprocess.Popen[bytes], node: str) -> None:
    """Nothing of the process's session left running, nothing registered at the master, no
    traceback in its output."""
    left = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True)
    assert left.stdout == ""
    assert ros.registrations_of(node) == []
    assert "Traceback" not in ros.log(name), ros.log(name)


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_signals_stop_the_node_through_rospy_with_exit_0(ros1, tmp_path, stop_signal):
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(PARAMS))
    with ros_system(tmp_path) as ros:
        node = ros.start("vinenav", vinenav_node_args("--params", str(params)))
        ros.wait_for_log("vinenav", STARTED)
        assert ros.stop(node, stop_signal) == 0, ros.log("vinenav")
        assert f"stopped (signal-{int(stop_signal)})" in ros.log("vinenav")
        assert_ended_cleanly(ros, "vinenav", node, "/vinenav_node")


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_rospys_master_lock_ends_the_start_up(ros1, tmp_path, stop_signal):
    # The window where the node once hung: rospy's own handler ran the whole shutdown inside the
    # signal handler, which then waited forever for the master proxy's lock its main thread held.
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(PARAMS))
    with ros_system(tmp_path) as ros:
        args = [sys.executable, WINDOW_PEER, str(int(stop_signal)), "--params", str(params)]
        node = ros.start("vinenav", args)
        assert node.wait(30) == 128 + stop_signal, ros.log("vinenav")
        log = ros.log("vinenav")
        assert f"vinenav: interrupted by {stop_signal.name} before the node started" in log, log
        assert_ended_cleanly(ros, "vinenav", node, "/vinenav_node")


def test_a_signal_at_any_moment_of_start_up_ends_the_node_cleanly(ros1, tmp_path):
    """Signals sent from 0 s to past the start (measured first) after the process starts: each
    run ends promptly (a hang fails) and cleanly, with 128 + signal before the node has started,
    0 after."""
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(PARAMS))
    with ros_system(tmp_path) as ros:
        t0 = time.monotonic()
        first = ros.start("first", vinenav_node_args("--params", str(params)))
        ros.wait_for_log("first", STARTED)
        start_s = time.monotonic() - t0
        assert ros.stop(first, signal.SIGINT) == 0, ros.log("first")
        outcomes = []
        delays_s = [*np.linspace(0.05, 1.5 * start_s, 12), 3.0 * start_s]
        for i, delay_s in enumerate(delays_s):
            sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
            name = f"run{i}"
            node = ros.start(name, vinenav_node_args("--params", str(params)))
            time.sleep(delay_s)
            node.send_signal(sig)
            code = node.wait(30)  # (a hang fails here)
            log = ros.log(name)
            if code != 0 and before_vinenav_ran(log):  # (Python's own start: not ours)
                continue
            if code == 0:
                assert f"stopped (signal-{int(sig)})" in log, log
            elif code != -signal.SIGINT:  # (see below)
                assert code == 128 + sig, log  # (said on stderr, unless typer was parsing)
            # -SIGINT: the interpreter ended by SIGINT, as CPython does when it saw an interrupt
            # it counts as unhandled (seen while typer parses the command line), still cleanly
            assert_ended_cleanly(ros, name, node, "/vinenav_node")
            outcomes.append(code == 0)
    assert not all(outcomes) and any(outcomes)  # the sweep spans the start-up


def before_vinenav_ran(log: str) -> bool:
    """The output is an interrupt's traceback from the interpreter's own start (no frame of
    vinenav's code but its package's ``__init__``)."""
    frames = re.findall(r'File "([^"]+)"', log)
    ours = [f for f in frames if "/vinenav/" in f and not f.endswith("vinenav/__init__.py")]
    return "KeyboardInterrupt" in log and not ours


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
        # registered is not started: a SIGTERM before the start-up's last step is exit 143
        ros.wait_for_log("vinenav", f"publishing {published}")
        assert ros.stop(node, signal.SIGTERM) == 0, ros.log("vinenav")
