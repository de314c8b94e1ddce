"""robot_localization's services on ``vinenav node``, called by a client built on
robot_localization's own service classes, with the real robot_localization beside it.

The client (service_peer.py) drives ``vinenav node`` (``/vn/loc``) and the real
``ekf_localization_node`` (``/rl/ekf``) at once: the same wheel odometry, the same calls at the
same moments. ROS 1 refuses a call whose service type or md5sum differs from the server's, so a
call that is answered proves the types; the numbers show each service's effect, on both nodes.
"""

from __future__ import annotations

import json
import re
import signal
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.ros1.harness import (
    RL_SERVICES,
    rl_node_args,
    rl_service_classes,
    ros_system,
    vinenav_node_args,
)

PEER = Path(__file__).with_name("service_peer.py")
PARAMS = {
    "frequency": 30.0,
    "two_d_mode": True,
    "publish_tf": False,
    "world_frame": "odom",
    "odom0": "/odom",
    "odom0_config": [False] * 6 + [True, True, False, False, False, True] + [False] * 3,
}
"""One filter fusing a wheel odometry's vx, vy and vyaw, the same for both nodes."""
NODES = {"/vn/loc": "vinenav", "/rl/ekf": "rl"}
"""Each node's private name and its process's name in the test."""
RATE_HZ = 30.0


def run_scenario(build_dir: Path, tmp_path: Path, scenario: str, **extra: object) -> dict:
    """Both nodes and the client; the client's JSON report, with the vinenav node's log."""
    params = {**PARAMS, **extra}
    params_path = tmp_path / "params.yaml"
    params_path.write_text(yaml.safe_dump(params))
    classes = rl_service_classes(build_dir, tmp_path / "rl_py")
    with ros_system(tmp_path) as ros:
        ros.set_param("/rl/ekf", params)
        rl = ros.start(
            "rl", rl_node_args(build_dir, "ekf_localization_node", "__ns:=rl", "__name:=ekf")
        )
        node = ros.start(
            "vinenav", vinenav_node_args("--params", str(params_path), "__ns:=vn", "__name:=loc")
        )
        peer = ros.start(
            "peer", ["/usr/bin/python3", str(PEER), scenario, *NODES], {"PYTHONPATH": str(classes)}
        )
        assert peer.wait(120) == 0, ros.log("peer")
        assert ros.stop(node, signal.SIGINT) == 0, ros.log("vinenav")
        ros.stop(rl, signal.SIGINT)
        report = json.loads(ros.log("peer").strip().splitlines()[-1])
        report["vinenav_log"] = ros.log("vinenav")
    return report


def during(outputs: list[list[float]], start_s: float, end_s: float) -> np.ndarray:
    """Rows (wall s, stamp s, x, y, yaw) received between two wall times."""
    rows = np.array(outputs).reshape(-1, 5)
    return rows[(rows[:, 0] >= start_s) & (rows[:, 0] < end_s)]


def test_the_service_types_are_robot_localizations(rl_oracle, tmp_path):
    from vinenav.ros1 import ensure_ros_python

    ensure_ros_python()
    from vinenav.ros1 import services

    ours = {
        "SetPose": services.service_class(services.SET_POSE),
        "ToggleFilterProcessing": services.service_class(services.TOGGLE),
    }
    classes = rl_service_classes(rl_oracle, tmp_path)
    for name in RL_SERVICES:
        header = (rl_oracle / "devel" / "include" / "robot_localization" / f"{name}.h").read_text()
        pattern = r"MD5Sum<\s*::robot_localization::" + name + r'\s*>.*?return "(\w+)"'
        gencpp_md5 = re.search(pattern, header, re.S)
        assert gencpp_md5 is not None
        generated = (classes / "robot_localization" / "srv" / f"_{name}.py").read_text()
        genpy_md5 = re.search(rf"class {name}\(object\):\n  _type +=.*\n  _md5sum = '(\w+)'",
                              generated)  # fmt: skip
        assert genpy_md5 is not None
        assert ours[name]._type == f"robot_localization/{name}"
        assert ours[name]._md5sum == gencpp_md5.group(1) == genpy_md5.group(1)


def test_set_pose_toggle_and_enable_act_as_in_robot_localization(rl_oracle, tmp_path):
    report = run_scenario(rl_oracle, tmp_path, "switch")
    ev = report["events"]
    ends = {}
    for ns in NODES:
        out = report["outputs"][ns]
        assert report["responses"][ns] == ["empty", True, False, True, "empty"], ns
        moving = during(out, 1.5, 2.0)
        assert 1.2 < moving[-1, 2] < 2.4, ns  # 1 m/s since 0 s
        # set_pose (the robot stands still): the published pose is the requested one
        held = during(out, ev["set_pose"] + 0.3, 3.0)
        assert len(held) >= 0.5 * RATE_HZ * (3.0 - ev["set_pose"] - 0.3), ns
        np.testing.assert_allclose(held[:, 2:5], np.tile([10.0, -5.0, 0.5], (len(held), 1)),
                                   atol=1e-3, err_msg=ns)  # fmt: skip
        # toggled off at 1 m/s (moving again since 3 s): the output goes on, the state holds
        # (no prediction either: robot_localization's filter time follows its cycles)
        last_on = during(out, 0.0, ev["toggle_off"])[-1, 2]
        assert 10.2 < last_on < 10.8, ns
        off = during(out, ev["toggle_off"] + 0.1, ev["toggle_on"])
        assert len(off) >= 0.7 * RATE_HZ * (ev["toggle_on"] - ev["toggle_off"] - 0.1), ns
        assert np.ptp(off[:, 2]) < 1e-3 and abs(off[0, 2] - last_on) < 0.05, ns
        assert np.all(np.diff(off[:, 1]) > 0), ns  # stamps advance
        # toggled on: fused again from there, at 1 m/s
        on = during(out, ev["toggle_on"], ev["end"])
        on_s = ev["enable"] - ev["toggle_on"]
        gain = during(out, ev["toggle_on"], ev["enable"])[-1, 2] - off[-1, 2]
        assert 0.7 * on_s < gain < 1.2 * on_s, (ns, gain)
        ends[ns] = on[-1, 2]
        print(f"{ns}: x {moving[-1, 2]:.3f} m at 2 s; after set_pose {len(held)} states, "
              f"max error {np.abs(held[:, 2:5] - [10.0, -5.0, 0.5]).max():.2e}; off "
              f"{len(off)} states, x moved {np.ptp(off[:, 2]):.2e} m; on: +{gain:.3f} m in "
              f"{on_s:.2f} s")  # fmt: skip
    print(f"final x: vinenav {ends['/vn/loc']:.3f} m, robot_localization {ends['/rl/ekf']:.3f} m")
    assert abs(ends["/vn/loc"] - ends["/rl/ekf"]) < 0.1, ends
    counts = report["diagnostics"]["/vn/loc: filter"]
    assert counts["set_pose_calls"] == "1" and counts["enabled"] == counts["processing"] == "1"
    assert int(counts["ignored_while_off"]) >= 0.7 * 50 * (ev["toggle_on"] - ev["toggle_off"])
    log = report["vinenav_log"]
    assert log.count("toggle: processing is already off") == 1, log
    assert log.count("set_pose (service)") == 1 and log.count("enable: already enabled") == 1


def test_disabled_at_startup_publishes_nothing_until_enable(rl_oracle, tmp_path):
    report = run_scenario(rl_oracle, tmp_path, "disabled", disabled_at_startup=True)
    ev = report["events"]
    first = {}
    for ns in NODES:
        out = report["outputs"][ns]
        assert report["responses"][ns] == ["empty", "empty"], ns
        assert len(during(out, 0.0, ev["enable"])) == 0, ns
        after = during(out, ev["enable"], ev["end"])
        assert len(after) >= 0.7 * RATE_HZ * (ev["end"] - ev["enable"]), ns
        first[ns] = after[0, 2]
        # what arrived while disabled was fused: 1 m/s since 0 s
        assert 0.7 * ev["enable"] < first[ns] < 1.2 * ev["enable"], (ns, first[ns])
    print(
        f"enabled at {ev['enable']:.3f} s; first x: vinenav {first['/vn/loc']:.3f} m, "
        f"robot_localization {first['/rl/ekf']:.3f} m"
    )
    assert abs(first["/vn/loc"] - first["/rl/ekf"]) < 0.1, first
    log = report["vinenav_log"]
    assert "disabled at startup: nothing is published until /vn/loc/enable is called" in log
    assert log.count("enable: the filter publishes from now on") == 1
    assert log.count("enable: already enabled") == 1


@pytest.fixture(autouse=True)
def _needs_ros(ros1):
    """Every test here needs ROS 1 (and the oracle, through its fixture)."""
