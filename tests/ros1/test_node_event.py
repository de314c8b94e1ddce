"""``vinenav node --publish-on-measurement`` live: a state for every message, published in its
callback, equal to the offline replay of the same messages through the streaming core.

The peer (``event_peer.py``) sends 300 wheel odometry messages at 100 Hz on one topic (one
connection: they arrive in order), then is silent for 1.5 s, and records every state.
``sensor_timeout`` is 1 s, so the node's 30 Hz cycles do not predict while messages come (a
loaded machine may stall a callback for tens of ms), and the only states are the messages' own;
after the last one, the timer goes on and publishes its timeout prediction.
"""

from __future__ import annotations

import json
import signal
from dataclasses import replace

import numpy as np
import pytest
import yaml

from tests.ros1.harness import ros_system, vinenav_node_args
from vinenav.io.rl_params import read_rl_params
from vinenav.io.rosbag.time import NS_PER_S, nanoseconds_from_seconds
from vinenav.stream.core import StreamCore
from vinenav.types import OdometrySample

PEER = __file__.replace("test_node_event.py", "event_peer.py")
PARAMS = {
    "frequency": 30.0,
    "sensor_timeout": 1.0,
    "two_d_mode": True,
    "world_frame": "odom",
    "odom0": "/odom",
    "odom0_config": [True, True, False, False, False, True, True, True] + [False] * 7,
}


def test_every_message_is_published_at_once_with_the_offline_state(ros1, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(PARAMS))
    with ros_system(tmp_path) as ros:
        node = ros.start(
            "vinenav", vinenav_node_args("--params", str(params), "--publish-on-measurement")
        )
        ros.wait_for_subscriber("/odom", "/vinenav_node")
        peer = ros.start("peer", ["/usr/bin/python3", PEER])
        assert peer.wait(60) == 0, ros.log("peer")
        assert ros.stop(node, signal.SIGINT) == 0, ros.log("vinenav")
    report = json.loads(ros.log("peer").strip().splitlines()[-1])
    sent = [(secs * NS_PER_S + nsecs, x) for secs, nsecs, x in report["sent"]]
    received = {secs * NS_PER_S + nsecs: rest for secs, nsecs, *rest in report["received"]}
    assert len(sent) == 300
    # (float seconds near 1.8e9 s hold a stamp to 0.24 us: a state's stamp is the nanosecond
    # nearest its float's exact value, as the node and the bag writer write it)
    assert {nanoseconds_from_seconds(ns / NS_PER_S) for ns, _ in sent} <= set(received)

    offline: dict[int, OdometrySample] = {}
    config = replace(read_rl_params(params), publish_on_measurement=True)
    core = StreamCore(config, on_output=lambda out: offline.setdefault(
        nanoseconds_from_seconds(out.state.stamp_s), out.state.odometry()))  # fmt: skip
    for ns, x in sent:
        stamp_s = ns / NS_PER_S
        sample = OdometrySample(
            stamp_s, "odom", "base_link", np.array([x, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]),
            np.eye(6) * 0.01, np.array([0.4, 0.0, 0.0]), np.zeros(3), np.eye(6) * 0.001,
        )  # fmt: skip
        core.feed("/odom", sample, stamp_s)
    last_ns = max(offline)
    predictions = sorted(set(received) - set(offline))
    assert predictions and min(predictions) >= last_ns + NS_PER_S  # (sensor_timeout: 1 s)
    for ns in predictions:  # forward at the filter's 0.4 m/s
        dt_s = (ns - last_ns) / NS_PER_S
        assert received[ns][0] - received[last_ns][0] == pytest.approx(0.4 * dt_s, abs=1e-3)
    assert set(offline) <= set(received)
    for ns, want in offline.items():
        x, y, qz, vx, var_x = received[ns]
        got = [x, y, qz, vx, var_x]
        expected = [*want.position_xyz[:2], want.quat_xyzw[2], want.linear_velocity[0],
                    want.pose_cov[0, 0]]  # fmt: skip
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12, err_msg=str(ns))
    assert received[last_ns][0] > 1.1  # (the filter followed the 1.196 m of the stream)
