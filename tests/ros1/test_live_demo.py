"""``make live-demo`` end to end (scripts/live_demo.sh): roscore, ``vinenav simulate --live``,
``vinenav node`` with its wheel and GNSS odometry, ``rosbag record``; then the reports.

Eight simulated seconds of thesis_straight, camera off (about 40 s of wall time). The simulator's
GNSS needs 5 s to reach an RTK fix, so the GNSS odometry starts at 5 s: its datum is the first
used fix (``vinenav gnss``'s rule without a datum), and the thesis filter (world frame ``odom``)
jumps there to the GNSS origin. That start-up jump, the same in the live node and offline, is most
of the ATE asserted below (0.95 m measured, both ways), not a failure of the node.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from tests.conftest import REPO_ROOT
from tests.ros1.harness import positions_by_stamp, rmse_on_common_stamps
from vinenav.evaluation.result import ExperimentResult
from vinenav.io.rosbag.read import read_samples
from vinenav.io.trajectories import read_tum
from vinenav.recording import SIM_TOPICS

SCRIPT = REPO_ROOT / "scripts" / "live_demo.sh"
DURATION_S = 8.0
NODE_VS_OFFLINE_M = 0.02
"""Live node vs ``vinenav fuse`` replaying the node's own recorded inputs, on stamps within 11 ms
of each other with no GNSS fix between them (measured 0.003-0.004 m; the pairs across the 2 m
jump at the first fix, 10 ms apart, would count that jump)."""
ATE_MARGIN_M = 0.02
"""The node's ATE may exceed the offline replay's by this much (measured: 0.950 vs 0.952 m)."""


def _run_demo(out: object, *options: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHON": sys.executable}
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(REPO_ROOT / "src"), env.get("PYTHONPATH")) if p
    )
    return subprocess.run(
        ["bash", str(SCRIPT), *options, str(out), str(DURATION_S)],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )


def test_live_demo_end_to_end(ros1, tmp_path):
    out = tmp_path / "live"
    result = _run_demo(out)
    assert result.returncode == 0, f"{result.stdout[-4000:]}\n{result.stderr[-6000:]}"
    assert (out / "live_demo.txt").is_file()
    live, sim = out / "live.bag", out / "sim"

    # what went over ROS 1 is what the simulator wrote to its own bag, message for message
    for topic in (SIM_TOPICS.imu, SIM_TOPICS.joint_states, SIM_TOPICS.gnss, SIM_TOPICS.scan,
                  SIM_TOPICS.ground_truth):  # fmt: skip
        written = [m.sample for m in read_samples(sim, [topic])]
        received = [m.sample for m in read_samples(live, [topic])]
        assert len(received) == len(written) > 0, topic
        assert [s.stamp_s for s in received] == [s.stamp_s for s in written], topic
    imu_sim = [m.sample for m in read_samples(sim, [SIM_TOPICS.imu])]
    imu_live = [m.sample for m in read_samples(live, [SIM_TOPICS.imu])]
    for a, b in zip(imu_sim, imu_live, strict=True):
        np.testing.assert_array_equal(a.angular_velocity, b.angular_velocity)
        np.testing.assert_array_equal(a.quat_xyzw, b.quat_xyzw)

    # the node ran its wheel and GNSS odometry and its filter at 30 Hz of simulated time
    node = positions_by_stamp(live, "/odometry/filtered")
    assert len(node[0]) >= 0.9 * 30 * DURATION_S
    assert len(positions_by_stamp(live, "/odometry/wheel")[0]) >= 0.9 * 50 * DURATION_S
    assert len(positions_by_stamp(live, "/odometry/gps")[0]) >= 10  # RTK-fixed fixes from 5 s

    # the front-ends count in /diagnostics: the last report before the end
    last: dict[str, dict[str, str]] = {}
    with AnyReader([live]) as reader:
        conns = [c for c in reader.connections if c.topic == "/diagnostics"]
        for conn, _, raw in reader.messages(connections=conns):
            for status in reader.deserialize(raw, conn.msgtype).status:
                last[status.name] = {kv.key: kv.value for kv in status.values}
    wheel, gnss = last["/vinenav_node: wheel odometry"], last["/vinenav_node: gnss odometry"]
    assert int(wheel["published"]) >= 0.8 * 50 * DURATION_S and wheel["skipped"] == "0"
    assert int(gnss["used"]) == int(gnss["published"]) >= 10
    assert int(gnss["rejected_quality"]) >= 0.8 * 5 * 5  # RTK float in the first 5 s

    # the live estimate is what vinenav fuse computes offline from the node's own inputs
    offline = read_tum(out / "offline_fuse.tum")
    assert offline.stamps_s is not None
    fixes_s = positions_by_stamp(live, "/odometry/gps")[0]
    rmse, pairs = rmse_on_common_stamps(
        node, (offline.stamps_s, offline.positions_xyz), breaks_s=fixes_s
    )
    print(f"node vs offline fuse: {rmse:.4f} m RMSE over {pairs} stamps")
    assert pairs >= 0.5 * len(node[0])
    assert rmse <= NODE_VS_OFFLINE_M

    # and scores as well against the truth (posyaw ATE of both, from vinenav evaluate)
    scores = json.loads((out / "node.json").read_text())["estimates"]
    ate_live, ate_offline = scores["live"]["ate"]["rmse"], scores["offline_fuse"]["ate"]["rmse"]
    print(f"ATE vs truth: live {ate_live:.4f} m, offline {ate_offline:.4f} m")
    assert ate_live <= ate_offline + ATE_MARGIN_M
    assert (out / "node_report" / "index.html").is_file()
    # the experiment's report on the simulator's bag scores the node's live estimate beside the
    # offline filters, with evaluate's number (its truth is the simulator's, not the recorded)
    result = ExperimentResult.from_json(json.loads((out / "report" / "summary.json").read_text()))
    in_report = result.ate_rmse("vinenav_node", "truth")
    offline_filter = result.ate_rmse("ekf_gps", "truth")
    print(f"experiment report: vinenav_node {in_report}, ekf_gps {offline_filter}")
    assert in_report == pytest.approx(ate_live, abs=1e-3)
    assert offline_filter is not None
    assert "vinenav_node" in (out / "report" / "index.html").read_text()


def test_live_demo_refuses_a_folder_it_did_not_write(tmp_path):
    (tmp_path / "mine.txt").write_text("a user's file")
    expected = (f"live_demo: {tmp_path} exists: give a new folder (--overwrite replaces one an "
                "earlier live demo wrote)")  # fmt: skip
    for options in ((), ("--overwrite",)):
        result = _run_demo(tmp_path, *options)
        assert result.returncode == 2
        assert result.stderr.strip().splitlines() == [expected]
        assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]
