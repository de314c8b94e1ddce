"""Latency and CPU share of ``vinenav node`` live on ROS 1 (localhost, wall-clock time).

A roscore on a free port, two ``vinenav node`` processes and this process as the robot: wheel
odometry at 50 Hz (``nav_msgs/Odometry``, twist), an IMU at 100 Hz (orientation, angular
velocity, acceleration) and a GNSS position at 5 Hz (``PoseWithCovarianceStamped``, the form
navsat_transform's output takes) for ``DURATION_S`` seconds, every message stamped with the wall
clock just before it is published (so no two share a stamp). The filters run at
``FREQUENCY_HZ``. For each state a filter publishes at a message's stamp, the latency is the
time from the newest fused message's stamp (its publication) to this process receiving the
estimate: transport both ways, the filter's work, and the wait for the filter's cycle where
there is one. States at other stamps (a cycle's prediction after ``sensor_timeout`` without
data, whose stamp is the cycle's time) are counted apart and left out. That is the latency of
the newest message a state holds; a periodic cycle's older messages waited longer. So, second,
for every message sent: the time from its stamp to the receipt of the first such state stamped
at or after it (the first estimate holding it). CPU share: the process's user + system time over
the measured window, in % of one core.

The filters, all on the same stream with the same parameters in the same runs:

* ``timer``: ``vinenav node``, robot_localization's periodic cycle (the default): a message waits
  for the next cycle, at most 1 / frequency;
* ``event``: ``vinenav node --publish-on-measurement``: the state is published in the message's
  callback (the cycles still run for robot_localization's timeout predictions);
* ``rl``: robot_localization's own ``ekf_localization_node`` (the 2.7.5 build of
  ``../shared/oracles``, from ``$VINENAV_RL_ORACLE`` or ``~/.cache/vinenav/rl-oracle``, as the
  tests build it), when it is built.

The sensors here run at multiples of the filter's rate on the same clock, so within one run the
wait for a periodic cycle is nearly constant: it is the phase between the filter's timer and the
sensors, which is set by when the node started. One run's median is therefore one phase, not
the node; the benchmark starts the filters afresh ``RUNS`` times and pools the latencies of all
runs (each run's median is printed too).

``bench_node.py [FREQUENCY_HZ]`` (the filters' frequency, default 100). Prints median, p99 and
the CPU share of each; the last line is the event mode's pooled median of the first measure
(newest message), ``node_event_latency_median VALUE ms``.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import xmlrpc.client
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vinenav.ros1 import ensure_ros_python

DURATION_S = 12.0
RUNS = 6
RL_BUILD = Path(os.environ.get("VINENAV_RL_ORACLE", Path.home() / ".cache/vinenav/rl-oracle"))
RL_NODE = RL_BUILD / "devel" / "lib" / "robot_localization" / "ekf_localization_node"
# (the filters' frequency; the argument is this script's own, not an importer's)
FREQUENCY_HZ = float(sys.argv[1]) if __name__ == "__main__" and len(sys.argv) > 1 else 100.0
PARAMS = {
    "frequency": FREQUENCY_HZ,
    "two_d_mode": True,
    "world_frame": "odom",
    "odom0": "/wheel/odom",
    "odom0_config": [False] * 6 + [True, True, False, False, False, True] + [False] * 3,
    "imu0": "/imu/data",
    "imu0_config": [False] * 5 + [True] + [False] * 5 + [True, True, False, False],
    "pose0": "/gnss/pose",
    "pose0_config": [True, True] + [False] * 13,
}


def free_port() -> int:
    """A TCP port nobody listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process, seconds (/proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def stop(proc: subprocess.Popen[bytes]) -> None:
    """SIGINT to the process's PID, then SIGKILL to its group (its id is its PID)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def robot_messages() -> tuple[Any, Any, Any]:
    """The robot's three messages (stamps to be set): wheel odometry at 0.4 m/s, a level IMU and
    a GNSS position, with their covariances (ROS 1 message objects)."""
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu

    odom, imu, gnss = Odometry(), Imu(), PoseWithCovarianceStamped()
    odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
    odom.twist.twist.linear.x = 0.4
    odom.twist.covariance = [0.001 if i % 7 == 0 else 0.0 for i in range(36)]
    imu.header.frame_id = "base_link"
    imu.orientation.w = 1.0
    for cov in ("orientation_covariance", "angular_velocity_covariance"):
        setattr(imu, cov, [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01])
    imu.linear_acceleration_covariance = [0.1, 0, 0, 0, 0.1, 0, 0, 0, 0.1]
    gnss.header.frame_id = "odom"
    gnss.pose.covariance = [0.0004 if i % 7 == 0 else 0.0 for i in range(36)]
    gnss.pose.pose.orientation.w = 1.0
    return odom, imu, gnss


def latencies_ms(
    received: list[tuple[float, int]], sent_ns: list[int], after_s: float
) -> tuple[list[float], list[float], int]:
    """The latencies (ms) of one filter in one run, after ``after_s``: of each state stamped at a
    sent message's stamp, receipt time minus stamp (the newest message it holds); of each sent
    message, the receipt of the first such state stamped at or after it minus its stamp (the
    first estimate holding it); and how many other states there were. (A filter's float seconds
    hold a stamp near 1.8e9 s to 0.24 us: a stamp within 1 us is the message's.)"""
    sent = np.sort(np.asarray(sent_ns, dtype=np.int64))
    newest, receipts, stamps, others = [], [], [], 0
    for receipt_s, stamp_ns in received:
        i = int(np.clip(np.searchsorted(sent, stamp_ns), 1, len(sent) - 1))
        if min(abs(int(sent[i]) - stamp_ns), abs(int(sent[i - 1]) - stamp_ns)) > 1000:
            others += stamp_ns >= after_s * 1e9
            continue
        receipts.append(receipt_s)
        stamps.append(stamp_ns)
        if stamp_ns >= after_s * 1e9:
            newest.append(1000.0 * (receipt_s - stamp_ns / 1e9))
    holding = np.maximum.accumulate(np.asarray(stamps, dtype=np.int64)) + 1000
    every = []
    for stamp_ns in sent[sent >= after_s * 1e9]:
        k = int(np.searchsorted(holding, stamp_ns))
        if k < len(holding):
            every.append(1000.0 * (receipts[k] - int(stamp_ns) / 1e9))
    return newest, every, others


def wait_until(done: Callable[[], bool], what: str, timeout_s: float = 60.0) -> None:
    deadline = time.time() + timeout_s
    while not done():
        if time.time() > deadline:
            raise TimeoutError(f"{what} did not happen within {timeout_s:g} s")
        time.sleep(0.05)


def main() -> None:
    ensure_ros_python()
    import rospy
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu

    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    os.environ.update(ROS_MASTER_URI=uri, ROS_HOSTNAME="127.0.0.1")
    work = Path(tempfile.mkdtemp(prefix="bench_node_"))
    os.environ.update(ROS_HOME=str(work), ROS_LOG_DIR=str(work))
    params = work / "params.yaml"
    params.write_text(yaml.safe_dump(PARAMS))
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    core = subprocess.Popen(["roscore", "-p", str(port)], **quiet)  # type: ignore[call-overload]
    who_runs = ["timer", "event"] + (["rl"] if RL_NODE.is_file() else [])
    received: dict[str, list[tuple[float, int]]] = {who: [] for who in who_runs}
    predictions = dict.fromkeys(who_runs, 0)
    pooled: dict[str, list[float]] = {who: [] for who in who_runs}
    per_message: dict[str, list[float]] = {who: [] for who in who_runs}
    cpu: dict[str, list[float]] = {who: [] for who in who_runs}
    procs: dict[str, subprocess.Popen[bytes]] = {}
    try:
        master = xmlrpc.client.ServerProxy(uri)

        def master_up() -> bool:
            try:
                master.getSystemState("/bench")
            except OSError:
                return False
            return True

        wait_until(master_up, "roscore start")
        master.setParam("/bench", "/rl", PARAMS)
        rospy.init_node("bench_node_robot", disable_signals=True)

        def on_filtered(msg: Odometry, who: str) -> None:
            received[who].append((time.time(), msg.header.stamp.to_nsec()))

        for who in who_runs:
            rospy.Subscriber(f"/{who}/odometry/filtered", Odometry, on_filtered, who,
                             tcp_nodelay=True)  # fmt: skip
        odom_pub = rospy.Publisher("/wheel/odom", Odometry, queue_size=100, tcp_nodelay=True)
        imu_pub = rospy.Publisher("/imu/data", Imu, queue_size=100, tcp_nodelay=True)
        gnss_pub = rospy.Publisher(
            "/gnss/pose", PoseWithCovarianceStamped, queue_size=100, tcp_nodelay=True
        )
        pubs = (odom_pub, imu_pub, gnss_pub)
        odom, imu, gnss = robot_messages()
        setup = RL_BUILD / "devel" / "setup.bash"
        vinenav = [sys.executable, "-m", "vinenav", "node", "--params", str(params)]
        commands = {
            "timer": [*vinenav, "__name:=timer", "odometry/filtered:=/timer/odometry/filtered",
                      "/tf:=/timer/tf"],
            "event": [*vinenav, "--publish-on-measurement", "__name:=event",
                      "odometry/filtered:=/event/odometry/filtered", "/tf:=/event/tf"],
            "rl": ["bash", "-c", f"source '{setup}' && exec '{RL_NODE}' __name:=rl "
                   "odometry/filtered:=/rl/odometry/filtered"],
        }  # fmt: skip
        for run in range(RUNS):
            for who in who_runs:
                received[who].clear()
                procs[who] = subprocess.Popen(commands[who], **quiet)  # type: ignore[call-overload]
            wait_until(
                lambda: min(p.get_num_connections() for p in pubs) >= len(who_runs),
                "the filters' subscriptions",
            )
            start = time.time()
            cpu_start = {who: cpu_seconds(p.pid) for who, p in procs.items()}
            tick = 0
            sent_ns: list[int] = []
            while time.time() - start < DURATION_S:
                imu.header.stamp = rospy.Time.from_sec(time.time())
                imu_pub.publish(imu)
                sent_ns.append(imu.header.stamp.to_nsec())
                if tick % 2 == 0:
                    odom.header.stamp = rospy.Time.from_sec(time.time())
                    odom_pub.publish(odom)
                    sent_ns.append(odom.header.stamp.to_nsec())
                if tick % 20 == 0:
                    gnss.header.stamp = rospy.Time.from_sec(time.time())
                    gnss.pose.pose.position.x = 0.4 * (time.time() - start)
                    gnss_pub.publish(gnss)
                    sent_ns.append(gnss.header.stamp.to_nsec())
                tick += 1
                time.sleep(max(0.0, start + tick / 100.0 - time.time()))
            elapsed = time.time() - start
            for who, proc in procs.items():
                cpu[who].append(100.0 * (cpu_seconds(proc.pid) - cpu_start[who]) / elapsed)
            time.sleep(0.5)
            for proc in procs.values():
                stop(proc)
            procs.clear()
            line = []
            for who in who_runs:
                warm, every, others = latencies_ms(received[who], sent_ns, start + 2.0)
                pooled[who] += warm
                per_message[who] += every
                predictions[who] += others
                line.append(f"{who} {np.median(warm):.2f} ms ({len(warm)} states)")
            print(f"run {run + 1}/{RUNS}: median latency " + ", ".join(line), flush=True)
    finally:
        for proc in procs.values():
            stop(proc)
        stop(core)
        shutil.rmtree(work, ignore_errors=True)  # ROS logs of the run: nothing to keep
    if "rl" not in who_runs:
        print(f"no robot_localization peer: {RL_NODE} is not built (tests/ros1 build it)")
    medians = {who: float(np.median(pooled[who])) for who in who_runs}
    for who in who_runs:
        p99 = np.percentile(pooled[who], 99)
        print(f"{who}: {RUNS} runs of {DURATION_S - 2:g} s (filter at {FREQUENCY_HZ:g} Hz), "
              f"{len(pooled[who])} states ({predictions[who]} others left out), "
              f"latency median {medians[who]:.2f} ms, "
              f"p99 {p99:.2f} ms, CPU {np.median(cpu[who]):.1f} % of a core; every message "
              f"({len(per_message[who])}) to the first state holding it: median "
              f"{np.median(per_message[who]):.2f} ms, p99 "
              f"{np.percentile(per_message[who], 99):.2f} ms")  # fmt: skip
    if "rl" in medians:
        for who in ("timer", "event"):
            print(f"node_{who}_vs_rl_latency_ratio {medians[who] / medians['rl']:.2f} x")
    print(f"node_event_every_message_latency_median {np.median(per_message['event']):.2f} ms")
    print(f"node_timer_latency_median {medians['timer']:.2f} ms")
    print(f"node_event_latency_p99 {np.percentile(pooled['event'], 99):.2f} ms")
    print(f"node_event_latency_median {medians['event']:.2f} ms")


if __name__ == "__main__":
    main()
