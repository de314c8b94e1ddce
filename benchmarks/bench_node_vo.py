"""``vinenav node``'s filter latency with and without its visual odometry running, and whether the
VO worker keeps up with a 15 fps RGB-D camera at real time (ROS 1 on localhost, wall clock).

Each run starts a fresh roscore and ``vinenav node`` with bench_node.py's filter (50 Hz wheel
odometry, 100 Hz IMU, 5 Hz GNSS position, the filter at 100 Hz) and ``--vo-params
configs/husky_vo.yaml``. This process is the robot: for ``PHASE_S`` seconds it publishes
bench_node's stream alone ("without VO": the worker is started and idle), then for ``PHASE_S``
more the same stream plus the RGB-D frames of a simulated recording (``thesis_straight`` with its
camera, 640x480, simulated once and kept in the temp folder) at 15 fps: colour, depth and
CameraInfo stamped with the wall clock when published, the recording's mounts latched on
``/tf_static``. The filter does not fuse ``odometry/vo``: it is the same filter in both phases, so
the difference is what the visual odometry's work costs it.

``bench_node_vo.py [event]``: with ``event`` the node runs with ``--publish-on-measurement``
(bench_node.py's event mode), else robot_localization's periodic cycle.

Per phase: the filter latency as bench_node.py measures it (newest fused message's stamp to the
estimate's receipt; the first second of each phase left out) and the CPU share of the node with
its worker processes (and of the node alone); with VO: frames sent, ``odometry/vo`` messages
received, frames dropped and tracked (the node's ``/diagnostics``), the tracker's ms/frame (its
median there), and the VO latency from a frame's publication to its odometry's receipt. Prints
each run, then the medians over ``RUNS``; the last line is ``node_latency_median_with_vo VALUE
ms``.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import xmlrpc.client
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bench_node import PARAMS, cpu_seconds, free_port, robot_messages, stop
from vinenav.io.rosbag.read import read_samples, read_static_transforms
from vinenav.pipeline.simulate import SimulateRequest, run_simulate
from vinenav.recording import SIM_TOPICS
from vinenav.ros1 import ensure_ros_python

RUNS = 3
PHASE_S = 8.0
WARM_S = 1.0
FPS = 15.0
CONFIGS = Path(__file__).resolve().parents[1] / "configs"
CAMERA_TOPICS = (SIM_TOPICS.colour, SIM_TOPICS.depth, SIM_TOPICS.camera_info)


def recording() -> Path:
    """A simulated run with the camera, PHASE_S + 1 s long (made once, kept in the temp folder)."""
    bag = Path(tempfile.gettempdir()) / f"vinenav_bench_node_vo_{PHASE_S + 1.0:g}s"
    if not (bag / "metadata.yaml").is_file():
        print(f"simulating {PHASE_S + 1.0:g} s of thesis_straight with the camera into {bag}")
        run_simulate(SimulateRequest(out=bag, preset="thesis_straight",
                                     duration_s=PHASE_S + 1.0, camera=True,
                                     overwrite=bag.exists()))  # fmt: skip
    return bag


def tree_cpu_seconds(pid: int) -> float:
    """CPU seconds of a process and of its children (the VO worker, multiprocessing's tracker)."""
    total = cpu_seconds(pid)
    children = Path(f"/proc/{pid}/task/{pid}/children")
    for child in children.read_text().split() if children.exists() else []:
        with contextlib.suppress(FileNotFoundError, ProcessLookupError):
            total += cpu_seconds(int(child))
    return total


def percentiles(values_ms: list[float]) -> tuple[float, float]:
    arr = np.asarray(values_ms)
    return float(np.median(arr)), float(np.percentile(arr, 99))


class Robot:
    """This process as the robot: its publishers and what it hears back from the node."""

    def __init__(self, static_tf: Any) -> None:
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseWithCovarianceStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import CameraInfo, Image, Imu
        from tf2_msgs.msg import TFMessage

        rospy.init_node("bench_node_vo_robot", disable_signals=True)
        self.filtered: list[tuple[float, float]] = []
        self.vo: list[tuple[float, float]] = []
        self.diagnostics: dict[str, str] = {}
        rospy.Subscriber("/odometry/filtered", Odometry, self.on_filtered, tcp_nodelay=True)
        rospy.Subscriber("/odometry/vo", Odometry, self.on_vo, tcp_nodelay=True)
        rospy.Subscriber("/diagnostics", DiagnosticArray, self.on_diagnostics)
        self.static = rospy.Publisher("/tf_static", TFMessage, queue_size=1, latch=True)
        self.static.publish(static_tf)
        self.odom_pub = rospy.Publisher("/wheel/odom", Odometry, queue_size=100, tcp_nodelay=True)
        self.imu_pub = rospy.Publisher("/imu/data", Imu, queue_size=100, tcp_nodelay=True)
        self.gnss_pub = rospy.Publisher(
            "/gnss/pose", PoseWithCovarianceStamped, queue_size=100, tcp_nodelay=True
        )
        self.camera_pubs = {
            SIM_TOPICS.colour: rospy.Publisher(SIM_TOPICS.colour, Image, queue_size=5,
                                               tcp_nodelay=True),
            SIM_TOPICS.depth: rospy.Publisher(SIM_TOPICS.depth, Image, queue_size=5,
                                              tcp_nodelay=True),
            SIM_TOPICS.camera_info: rospy.Publisher(SIM_TOPICS.camera_info, CameraInfo,
                                                    queue_size=5, tcp_nodelay=True),
        }  # fmt: skip
        self.pubs = [self.odom_pub, self.imu_pub, self.gnss_pub, *self.camera_pubs.values()]
        self.odom, self.imu, self.gnss = robot_messages()

    def on_filtered(self, msg: Any) -> None:
        self.filtered.append((time.time(), msg.header.stamp.to_sec()))

    def on_vo(self, msg: Any) -> None:
        self.vo.append((time.time(), msg.header.stamp.to_sec()))

    def on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            if status.name.endswith("visual odometry"):
                self.diagnostics.update({kv.key: kv.value for kv in status.values})

    def wait_for(self, node: subprocess.Popen[bytes], log: Path) -> None:
        """Until the node subscribes to every topic published here (a new node each run)."""
        deadline = time.monotonic() + 120.0
        while min(p.get_num_connections() for p in self.pubs) == 0:
            if time.monotonic() > deadline or node.poll() is not None:
                raise RuntimeError(f"the node did not subscribe:\n{log.read_text()}")
            time.sleep(0.05)
        time.sleep(0.5)  # (and the node's own subscribers to its outputs)

    def drive(
        self, node_pid: int, frames: list[list[tuple[str, Any]]]
    ) -> tuple[float, float, float, list[float], list[float]]:
        """PHASE_S s of the stream, then PHASE_S s with the frames at FPS; returns the phase
        times (start, VO start, end), the CPU seconds at those times (node and workers, node
        alone: six numbers) and the frames' stamps."""
        import rospy

        self.filtered.clear()
        self.vo.clear()
        self.diagnostics.clear()
        odom, imu, gnss = self.odom, self.imu, self.gnss
        start = time.time()
        vo_start = start + PHASE_S
        end = vo_start + PHASE_S
        sent: list[float] = []
        cpu = [tree_cpu_seconds(node_pid), cpu_seconds(node_pid)]
        tick = 0
        while time.time() < end:
            now_s = time.time()
            now = rospy.Time.from_sec(now_s)
            imu.header.stamp = now
            self.imu_pub.publish(imu)
            if tick % 2 == 0:
                odom.header.stamp = now
                self.odom_pub.publish(odom)
            if tick % 20 == 0:
                gnss.header.stamp = now
                gnss.pose.pose.position.x = 0.4 * (now_s - start)
                self.gnss_pub.publish(gnss)
            due = now_s >= vo_start + len(sent) / FPS
            if now_s >= vo_start and len(sent) < len(frames) and due:
                stamp = rospy.Time.from_sec(time.time())
                for topic, msg in frames[len(sent)]:
                    msg.header.stamp = stamp
                    self.camera_pubs[topic].publish(msg)
                sent.append(stamp.to_sec())
            if len(cpu) == 2 and now_s >= vo_start:
                cpu += [tree_cpu_seconds(node_pid), cpu_seconds(node_pid)]
            tick += 1
            time.sleep(max(0.0, start + tick / 100.0 - time.time()))
        cpu += [tree_cpu_seconds(node_pid), cpu_seconds(node_pid)]
        time.sleep(2.5)  # the last frames' odometry and a diagnostics report
        return start, vo_start, end, cpu, sent


EVENT_MODE = sys.argv[1:] == ["event"]


def one_run(robot: Robot, frames: list[list[tuple[str, Any]]], work: Path) -> dict[str, float]:
    """A fresh node driven through both phases; its numbers."""
    params = work / "params.yaml"
    params.write_text(yaml.safe_dump(PARAMS))
    log_path = work / "node.log"
    with log_path.open("wb") as log:
        node = subprocess.Popen(
            [sys.executable, "-m", "vinenav", "node", "--params", str(params),
             "--vo-params", str(CONFIGS / "husky_vo.yaml"),
             *(["--publish-on-measurement"] if EVENT_MODE else [])],
            stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
        )  # fmt: skip
    try:
        robot.wait_for(node, log_path)
        start, vo_start, end, cpu, sent = robot.drive(node.pid, frames)
    finally:
        stop(node)
    out: dict[str, float] = {}
    for name, (lo, hi) in (("without_vo", (start, vo_start)), ("with_vo", (vo_start, end))):
        latency = [1000.0 * (r - s) for r, s in robot.filtered if lo + WARM_S < s <= hi]
        out[f"latency_median_{name}"], out[f"latency_p99_{name}"] = percentiles(latency)
    out["cpu_pct_without_vo"] = 100.0 * (cpu[2] - cpu[0]) / PHASE_S
    out["cpu_pct_with_vo"] = 100.0 * (cpu[4] - cpu[2]) / PHASE_S
    out["cpu_pct_node_alone_with_vo"] = 100.0 * (cpu[5] - cpu[3]) / PHASE_S
    sent_set = set(np.round(sent, 6))
    vo_latency = [1000.0 * (r - s) for r, s in robot.vo if round(s, 6) in sent_set]
    diagnostics = robot.diagnostics
    out["frames_sent"] = float(len(sent))
    out["vo_received"] = float(len(robot.vo))
    out["frames_tracked"] = float(diagnostics.get("tracked", "nan"))
    out["frames_dropped"] = float(diagnostics.get("dropped", "nan"))
    out["worker_ms_median"] = float(diagnostics.get("worker_ms_median", "nan"))
    out["vo_latency_median"], out["vo_latency_p99"] = percentiles(vo_latency or [math.nan])
    return out


def main() -> None:
    ensure_ros_python()
    from vinenav.ros1 import messages

    bag = recording()
    by_stamp: dict[float, list[tuple[str, Any]]] = {}
    for message in read_samples(bag, list(CAMERA_TOPICS)):
        by_stamp.setdefault(message.sample.stamp_s, []).append(
            (message.topic, messages.message_from_sample(message.sample))
        )
    frames = [group for _, group in sorted(by_stamp.items()) if len(group) == 3]
    frames = frames[: int(PHASE_S * FPS)]
    static_tf = messages.static_tf_message(read_static_transforms(bag), 0.0)
    mode = "event mode" if EVENT_MODE else "timer mode"
    print(f"{len(frames)} RGB-D frames of {bag}; {RUNS} runs of {PHASE_S:g} s without VO, then "
          f"{PHASE_S:g} s with it ({mode}); load average {os.getloadavg()[0]:.1f}")  # fmt: skip
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    work = Path(tempfile.mkdtemp(prefix="bench_node_vo_"))
    os.environ.update(ROS_MASTER_URI=uri, ROS_HOSTNAME="127.0.0.1", ROS_HOME=str(work),
                      ROS_LOG_DIR=str(work))  # fmt: skip
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    core = subprocess.Popen(["roscore", "-p", str(port)], **quiet)  # type: ignore[call-overload]
    runs = []
    try:
        master = xmlrpc.client.ServerProxy(uri)
        for _ in range(300):
            try:
                master.getSystemState("/bench")
                break
            except OSError:
                time.sleep(0.1)
        robot = Robot(static_tf)
        for i in range(RUNS):
            result = one_run(robot, frames, work)
            runs.append(result)
            print(f"run {i + 1}: " + ", ".join(f"{k} {v:.1f}" for k, v in result.items()),
                  flush=True)  # fmt: skip
    finally:
        stop(core)
        shutil.rmtree(work, ignore_errors=True)  # ROS logs of the run: nothing to keep
    median = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    print(f"load average {os.getloadavg()[0]:.1f} (2 cores shared with other jobs)")
    print(f"node_latency_p99_without_vo {median['latency_p99_without_vo']:.2f} ms")
    print(f"node_latency_p99_with_vo {median['latency_p99_with_vo']:.2f} ms")
    print(f"node_cpu_share_without_vo {median['cpu_pct_without_vo']:.1f} %")
    print(f"node_cpu_share_with_vo {median['cpu_pct_with_vo']:.1f} % (node + worker)")
    print(f"node_cpu_share_node_alone_with_vo {median['cpu_pct_node_alone_with_vo']:.1f} %")
    print(f"vo_frames_sent {median['frames_sent']:.0f} frames")
    print(f"vo_frames_tracked {median['frames_tracked']:.0f} frames")
    print(f"vo_frames_dropped {max(r['frames_dropped'] for r in runs):.0f} frames (most of a run)")
    print(f"vo_worker_ms_per_frame {median['worker_ms_median']:.1f} ms")
    print(f"vo_latency_median {median['vo_latency_median']:.1f} ms (frame published -> odometry)")
    print(f"vo_latency_p99 {median['vo_latency_p99']:.1f} ms")
    print(f"node_latency_median_without_vo {median['latency_median_without_vo']:.2f} ms")
    print(f"node_latency_median_with_vo {median['latency_median_with_vo']:.2f} ms")


if __name__ == "__main__":
    main()
