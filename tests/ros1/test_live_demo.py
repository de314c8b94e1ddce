"""``make live-demo`` end to end (scripts/live_demo.sh): roscore, ``vinenav simulate --live
--rate auto`` with the camera, one ``vinenav node`` running the thesis' GPS filter, its VO filter
and the fused filter with the wheel, GNSS and visual odometry, ``rosbag record``; then the
reports.

Eight simulated seconds of thesis_straight (75-85 s of wall time at load average 2, 140-160 s at
10: the camera renders at 0.3-0.5 of real time while the node's visual odometry runs beside
it). The simulator's GNSS needs 5 s to reach an RTK fix, so the GNSS odometry starts at 5 s: its
datum is the first used fix (``vinenav gnss``'s rule without a datum), and the filters reading it
(world frame ``odom``) jump there to the GNSS origin. That start-up jump, the same in the live node
and offline, is most of the GPS and fused filters' ATE asserted below (0.95 m measured, both
ways), not a failure of the node.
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
from vinenav.recording import SIM_TOPICS, VO_ODOM_TOPIC

SCRIPT = REPO_ROOT / "scripts" / "live_demo.sh"
DURATION_S = 8.0
FREQUENCY_HZ = 30.0
"""The three filters' ``frequency``."""
FILTERS = {"thesis_ekf_gps": ("live_ekf_gps", "ekf_gps"),
           "thesis_ekf_vo": ("live_ekf_vo", "ekf_vo"),
           "fused_ekf": ("live_ekf_fused", "ekf_fused")}  # fmt: skip
"""Filter node: its live and its offline estimate's names in the experiment report."""
NODE_VS_OFFLINE_M = 0.02
"""Live node vs ``vinenav fuse`` replaying the node's own recorded inputs, on stamps within 11 ms
of each other with no GNSS fix between them (measured 0.0037-0.0039 m for the GPS filter and
0.0037-0.0038 m for the VO filter, which rewinds for its late visual odometry; the pairs across the
2 m jump at the first fix, 10 ms apart, would count that jump). Not asserted for the fused filter
(0.042-0.043 m measured): before the first fix its position comes from the late VO's forward
speed alone, and each live state holds what had arrived by its cycle, which the replay cannot
reproduce from the recording's times."""
JUMP_CYCLES = 3
"""Filter cycles after the first GNSS fix left out of the live-vs-replay comparison (measured: the
jump landed one cycle apart in 2 of 8 runs, 2 m on one pair, 0.13 m RMSE)."""
ATE_MARGIN_M = 0.02
"""A filter's live ATE may exceed its offline replay's by this much (measured: GPS 0.950-0.953 vs
0.952 m, VO 0.0037-0.0041 m both, fused 0.936-0.948 vs 0.938-0.948 m)."""


def _run_demo(out: object, *options: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHON": sys.executable, "COLUMNS": "200"}  # (rich: lines unwrapped)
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
    # (stderr: a command's error line, then the tails of the logs)
    failure = f"{result.stdout[-3000:]}\n{result.stderr[:3000]}\n[...]\n{result.stderr[-3000:]}"
    assert result.returncode == 0, failure
    assert (out / "live_demo.txt").is_file()
    live, sim = out / "live.bag", out / "sim"
    print(next(line for line in result.stdout.splitlines() if "live at the run's pace" in line))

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

    # each filter published its states at its frequency in simulated time, under a /clock that
    # never stalled the node's timer: within 10 % of 30 per simulated second, over the whole run
    for name in FILTERS:
        stamps = positions_by_stamp(live, f"/{name}/odometry/filtered")[0]
        span = stamps[-1] - stamps[0]
        per_s = (len(stamps) - 1) / span
        print(f"{name}: {len(stamps)} states over {span:.2f} s of simulated time: {per_s:.2f}/s")
        assert span >= DURATION_S - 0.5
        assert abs(per_s - FREQUENCY_HZ) <= 0.1 * FREQUENCY_HZ
        # and not in bursts: on the 10 ms /clock the steps are 0.03-0.05 s (at a fixed rate the
        # camera cannot keep, the 95th percentile is 0.17 s; a node starved of CPU by a loaded
        # machine may miss the odd tick: 0.12 s once)
        steps = np.diff(stamps)
        step_95 = np.percentile(steps, 95)
        print(f"{name}: steps {step_95:.3f} s (95th percentile), at most {steps.max():.3f} s")
        assert step_95 <= 2.0 / FREQUENCY_HZ, name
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
    vo = last["/vinenav_node: visual odometry"]
    assert int(wheel["published"]) >= 0.8 * 50 * DURATION_S and wheel["skipped"] == "0"
    assert int(gnss["used"]) == int(gnss["published"]) >= 10
    assert int(gnss["rejected_quality"]) >= 0.8 * 5 * 5  # RTK float in the first 5 s
    # every camera frame reached the visual odometry, which tracked it (the first may come
    # before the first CameraInfo: topics do not keep order between them; it is counted)
    frames = [m.sample.stamp_s for m in read_samples(sim, [SIM_TOPICS.colour])]
    vo_stamps = [m.sample.stamp_s for m in read_samples(live, [VO_ODOM_TOPIC])]
    early = int(vo["before_camera_info"])
    assert len(frames) >= 15 * DURATION_S and early <= 1
    assert vo_stamps == frames[early:]
    assert vo["dropped"] == "0" and vo["lost"] == "0"
    for name in ("thesis_ekf_vo", "fused_ekf"):  # the filters used the visual odometry
        vo_input = "odom1" if name == "thesis_ekf_vo" else "odom2"
        fused = int(last[f"/vinenav_node: {name}: {vo_input}"]["fused"])
        assert fused >= 0.8 * 15 * (DURATION_S - 1.0), name

    # each live estimate is what vinenav fuse computes offline from the node's own inputs, and
    # scores as well against the truth (posyaw ATE of both, from vinenav evaluate)
    fixes_s = positions_by_stamp(live, "/odometry/gps")[0]
    report = ExperimentResult.from_json(json.loads((out / "report" / "summary.json").read_text()))
    html = (out / "report" / "index.html").read_text()
    for name, (label, offline_label) in FILTERS.items():
        stamps, positions = positions_by_stamp(live, f"/{name}/odometry/filtered")
        # (live, the first fix may land a cycle later than in the replay: the 2 m jump to the
        # GNSS origin is then on different stamps, which is arrival timing, not the filter)
        settled = (stamps < fixes_s[0]) | (stamps >= fixes_s[0] + JUMP_CYCLES / FREQUENCY_HZ)
        node = (stamps[settled], positions[settled])
        offline = read_tum(out / "node" / name / "offline_fuse.tum")
        assert offline.stamps_s is not None
        rmse, pairs = rmse_on_common_stamps(
            node, (offline.stamps_s, offline.positions_xyz), breaks_s=fixes_s
        )
        scores = json.loads((out / "node" / name / "scores.json").read_text())["estimates"]
        ate_live, ate_offline = scores["live"]["ate"]["rmse"], scores["offline_fuse"]["ate"]["rmse"]
        # the experiment's report on the simulator's bag scores the live estimate beside the
        # offline filters, with evaluate's number (its truth is the simulator's, not the recorded)
        in_report = report.ate_rmse(label, "truth")
        offline_filter = report.ate_rmse(offline_label, "truth")
        print(f"{name}: live vs offline fuse {rmse:.4f} m RMSE over {pairs} stamps; ATE vs truth: "
              f"live {ate_live:.4f} m, offline replay {ate_offline:.4f} m; report: {label} "
              f"{in_report}, {offline_label} {offline_filter}")  # fmt: skip
        assert pairs >= 0.5 * len(stamps)
        if name != "fused_ekf":
            assert rmse <= NODE_VS_OFFLINE_M, name
        assert ate_live <= ate_offline + ATE_MARGIN_M, name
        assert (out / "node" / name / "report" / "index.html").is_file()
        assert in_report == pytest.approx(ate_live, abs=1e-3)
        assert offline_filter is not None
        assert label in html


def test_live_demo_refuses_a_folder_it_did_not_write(tmp_path):
    (tmp_path / "mine.txt").write_text("a user's file")
    expected = (f"live_demo: {tmp_path} exists: give a new folder (--overwrite replaces one an "
                "earlier live demo wrote)")  # fmt: skip
    for options in ((), ("--overwrite",)):
        result = _run_demo(tmp_path, *options)
        assert result.returncode == 2
        assert result.stderr.strip().splitlines() == [expected]
        assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]
