"""Latency and CPU share of ``vinenav node`` live on ROS 1 (localhost, wall-clock time).

A roscore on a free port, ``vinenav node`` as its own process, and this process as the robot:
wheel odometry at 50 Hz (``nav_msgs/Odometry``, twist), an IMU at 100 Hz (orientation, angular
velocity, acceleration) and a GNSS position at 5 Hz (``PoseWithCovarianceStamped``, the form
navsat_transform's output takes) for ``DURATION_S`` seconds, every message stamped with the wall
clock when it is published. The node's filter runs at ``FREQUENCY_HZ``. For each state it
publishes, the latency is the time from the newest fused message's stamp (its publication) to
this process receiving the estimate: transport both ways plus the wait for the filter's cycle
(at most 1 / frequency, as robot_localization's timer-driven node). CPU share: the node's user +
system time over the measured window, in % of one core.

Prints median, p99 and the CPU share; the last line is ``node_latency_median VALUE ms``.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import xmlrpc.client
from pathlib import Path

import numpy as np
import yaml

from vinenav.ros1 import ensure_ros_python

DURATION_S = 20.0
FREQUENCY_HZ = 100.0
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
    node = None
    try:
        master = xmlrpc.client.ServerProxy(uri)
        for _ in range(300):
            try:
                master.getSystemState("/bench")
                break
            except OSError:
                time.sleep(0.1)
        node = subprocess.Popen(  # type: ignore[call-overload]
            [sys.executable, "-m", "vinenav", "node", "--params", str(params)], **quiet
        )
        rospy.init_node("bench_node_robot", disable_signals=True)
        received: list[tuple[float, float]] = []

        def on_filtered(msg: Odometry) -> None:
            received.append((time.time(), msg.header.stamp.to_sec()))

        rospy.Subscriber("/odometry/filtered", Odometry, on_filtered, tcp_nodelay=True)
        odom_pub = rospy.Publisher("/wheel/odom", Odometry, queue_size=100, tcp_nodelay=True)
        imu_pub = rospy.Publisher("/imu/data", Imu, queue_size=100, tcp_nodelay=True)
        gnss_pub = rospy.Publisher(
            "/gnss/pose", PoseWithCovarianceStamped, queue_size=100, tcp_nodelay=True
        )
        while min(p.get_num_connections() for p in (odom_pub, imu_pub, gnss_pub)) == 0:
            time.sleep(0.05)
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
        start = time.time()
        cpu_start = cpu_seconds(node.pid)
        tick = 0
        while time.time() - start < DURATION_S:
            now = rospy.Time.from_sec(time.time())
            imu.header.stamp = now
            imu_pub.publish(imu)
            if tick % 2 == 0:
                odom.header.stamp = now
                odom_pub.publish(odom)
            if tick % 20 == 0:
                gnss.header.stamp = now
                gnss.pose.pose.position.x = 0.4 * (time.time() - start)
                gnss_pub.publish(gnss)
            tick += 1
            time.sleep(max(0.0, start + tick / 100.0 - time.time()))
        cpu_share = 100.0 * (cpu_seconds(node.pid) - cpu_start) / (time.time() - start)
        time.sleep(0.5)
    finally:
        if node is not None:
            stop(node)
        stop(core)
    warm = [(r, s) for r, s in received if s > start + 2.0]  # after the first 2 s
    latency_ms = 1000.0 * np.array([r - s for r, s in warm])
    print(f"states received: {len(warm)} in {DURATION_S - 2:g} s (filter at {FREQUENCY_HZ:g} Hz)")
    print(f"node_latency_p99 {np.percentile(latency_ms, 99):.2f} ms")
    print(f"node_cpu_share {cpu_share:.1f} %")
    print(f"node_latency_median {np.median(latency_ms):.2f} ms")


if __name__ == "__main__":
    main()
