"""Two filters in one ``vinenav node`` (the dual-EKF pattern): a local one in ``odom`` and a global
one in ``map`` read one YAML; the local filter's ``odom → base_link`` reaches the global one
inside the process, which then publishes ``map → odom``. Fed by 20 s of test2.bag."""

from __future__ import annotations

import signal
import time

import numpy as np
import yaml
from rosbags.highlevel import AnyReader

from tests.ros1.harness import positions_by_stamp, ros_system, vinenav_node_args
from tests.ros1.test_node_vs_rl import ros1_params


def test_local_and_global_filters_in_one_node(ros1, test_data, tmp_path):
    base = ros1_params(test_data, "ekf", tmp_path / "flat.yaml")
    dual = {
        "ekf_local": {"ros__parameters": {**base, "world_frame": "odom"}},
        "ekf_global": {"ros__parameters": {**base, "world_frame": "map"}},
    }
    params = tmp_path / "dual.yaml"
    params.write_text(yaml.safe_dump(dual))
    record = tmp_path / "dual.bag"
    with ros_system(tmp_path) as ros:
        ros.set_param("/use_sim_time", True)
        node = ros.start("vinenav", vinenav_node_args("--params", str(params)))
        recorder = ros.start(
            "record",
            ["rosbag", "record", "-O", str(record), "__name:=record", "/tf",
             "/ekf_local/odometry/filtered", "/ekf_global/odometry/filtered"],
        )  # fmt: skip
        ros.wait_for_subscriber("/imu/data", "/vinenav_node")
        ros.wait_for_subscriber("/ekf_global/odometry/filtered", "/record")
        ros.wait_for_subscriber("/ekf_local/odometry/filtered", "/record")
        bag = test_data / "robot_localization" / "test2.bag"
        play = ros.start("play", ["rosbag", "play", "--clock", "--hz", "1000", "-q", "-d", "2",
                                  "-u", "20", str(bag)])  # fmt: skip
        assert play.wait(120) == 0, ros.log("play")
        time.sleep(1.0)  # (wall time for the last messages to land)
        assert ros.stop(node, signal.SIGINT) == 0, ros.log("vinenav")
        ros.stop(recorder, signal.SIGINT)
    local = positions_by_stamp(record, "/ekf_local/odometry/filtered")
    global_ = positions_by_stamp(record, "/ekf_global/odometry/filtered")
    assert len(local[0]) > 500 and len(global_[0]) > 500
    pairs: dict[tuple[str, str], list[np.ndarray]] = {}
    with AnyReader([record]) as reader:
        conns = [c for c in reader.connections if c.topic == "/tf"]
        for conn, _, raw in reader.messages(connections=conns):
            for tf in reader.deserialize(raw, conn.msgtype).transforms:
                t = tf.transform.translation
                pairs.setdefault((tf.header.frame_id, tf.child_frame_id), []).append(
                    np.array([t.x, t.y, t.z])
                )
    assert set(pairs) == {("odom", "base_link"), ("map", "odom")}
    assert len(pairs[("map", "odom")]) > 500
    # the same data, at the same times, in both filters (the map filter ticks after the local
    # one and takes its odom -> base_link of the same stamp): map and odom coincide
    offsets = np.linalg.norm(np.array(pairs[("map", "odom")]), axis=1)
    print(f"map -> odom translation: median {np.median(offsets):.4f} m, max {offsets.max():.4f} m")
    assert offsets.max() < 1e-9
