"""A live peer of ``vinenav node`` (run with Debian's python3 and rospy): feeds bad input, listens.

Publishes wheel odometry (/odom) and an IMU (/imu) at 50 Hz of wall time for 4 s: good data, then
at 1 s one odometry with a NaN covariance, one odometry stamped 0.5 s in the past and one IMU
message whose frame id starts with '/'; at 2 s the IMU stops. Prints one JSON line: how many
filtered states arrived (in all, and after the IMU stopped) and the last /diagnostics values of
each sensor.
"""

from __future__ import annotations

import json
import math
import time

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu

received = {"all": 0, "after_imu_stopped": 0}
diagnostics: dict[str, dict[str, str]] = {}
imu_stopped_at = math.inf


def on_filtered(msg: Odometry) -> None:
    received["all"] += 1
    if time.monotonic() > imu_stopped_at + 0.5:
        received["after_imu_stopped"] += 1


def on_diagnostics(msg: DiagnosticArray) -> None:
    for status in msg.status:
        diagnostics[status.name.split(": ")[-1]] = {kv.key: kv.value for kv in status.values}


def odometry(stamp: rospy.Time, vx: float) -> Odometry:
    msg = Odometry()
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, "odom", "base_link"
    msg.twist.twist.linear.x = vx
    msg.twist.covariance = [0.01 if i % 7 == 0 else 0.0 for i in range(36)]
    msg.pose.covariance = [0.01 if i % 7 == 0 else 0.0 for i in range(36)]
    msg.pose.pose.orientation.w = 1.0
    return msg


def imu(stamp: rospy.Time, frame: str = "base_link") -> Imu:
    msg = Imu()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.orientation.w = 1.0
    msg.orientation_covariance = [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01]
    msg.angular_velocity_covariance = [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01]
    msg.linear_acceleration_covariance = [-1.0, 0, 0, 0, 0, 0, 0, 0, 0]
    return msg


def main() -> None:
    global imu_stopped_at
    rospy.init_node("bad_input_peer")
    odom_pub = rospy.Publisher("/odom", Odometry, queue_size=100)
    imu_pub = rospy.Publisher("/imu", Imu, queue_size=100)
    rospy.Subscriber("/odometry/filtered", Odometry, on_filtered)
    rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics)
    while odom_pub.get_num_connections() == 0 or imu_pub.get_num_connections() == 0:
        time.sleep(0.05)
    start = time.monotonic()
    rate = rospy.Rate(50)
    sent_bad = False
    while time.monotonic() - start < 4.0:
        now = rospy.Time.now()
        elapsed = time.monotonic() - start
        odom_pub.publish(odometry(now, 0.5))
        if elapsed < 2.0:
            imu_pub.publish(imu(now))
        elif imu_stopped_at == math.inf:
            imu_stopped_at = time.monotonic()
        if elapsed > 1.0 and not sent_bad:
            sent_bad = True
            bad = odometry(now + rospy.Duration(0.001), 0.5)
            bad.twist.covariance = [math.nan] * 36
            odom_pub.publish(bad)
            odom_pub.publish(odometry(now - rospy.Duration(0.5), 0.5))
            imu_pub.publish(imu(now + rospy.Duration(0.001), "/base_link"))
        rate.sleep()
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline and diagnostics.get("imu0", {}).get("stopped") != "1":
        time.sleep(0.1)
    print(json.dumps({"received": received, "diagnostics": diagnostics}), flush=True)


if __name__ == "__main__":
    main()
