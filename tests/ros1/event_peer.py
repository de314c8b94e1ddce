"""A live peer of ``vinenav node --publish-on-measurement`` (run with Debian's python3 and rospy).

Publishes wheel odometry on /odom (pose x growing 4 mm a message, twist 0.4 m/s, covariances) at
100 Hz of wall time for 3 s, each stamped when it is sent, on one topic (so it arrives in
order), then waits 1.5 s; it listens to /odometry/filtered all along. Prints one JSON line:
every message sent (stamp as seconds and nanoseconds, x) and every state received (stamp, x, y,
yaw's quaternion z, vx, the variance of x).
"""

from __future__ import annotations

import json
import time

import rospy
from nav_msgs.msg import Odometry

received: list[list[float]] = []


def on_filtered(msg: Odometry) -> None:
    pose, twist = msg.pose.pose, msg.twist.twist
    received.append(
        [
            msg.header.stamp.secs,
            msg.header.stamp.nsecs,
            pose.position.x,
            pose.position.y,
            pose.orientation.z,
            twist.linear.x,
            msg.pose.covariance[0],
        ]
    )


def main() -> None:
    rospy.init_node("event_peer")
    pub = rospy.Publisher("/odom", Odometry, queue_size=100, tcp_nodelay=True)
    sub = rospy.Subscriber("/odometry/filtered", Odometry, on_filtered, tcp_nodelay=True)
    while pub.get_num_connections() == 0 or sub.get_num_connections() == 0:
        time.sleep(0.05)
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
    msg.pose.pose.orientation.w = 1.0
    msg.pose.covariance = [0.01 if i % 7 == 0 else 0.0 for i in range(36)]
    msg.twist.twist.linear.x = 0.4
    msg.twist.covariance = [0.001 if i % 7 == 0 else 0.0 for i in range(36)]
    sent = []
    start = time.monotonic()
    for k in range(300):
        msg.header.stamp = rospy.Time.now()
        msg.pose.pose.position.x = 0.004 * k
        pub.publish(msg)
        sent.append([msg.header.stamp.secs, msg.header.stamp.nsecs, msg.pose.pose.position.x])
        time.sleep(max(0.0, start + (k + 1) / 100.0 - time.monotonic()))
    time.sleep(1.5)  # (the node's sensor_timeout is 1 s: one prediction comes)
    print(json.dumps({"sent": sent, "received": received}), flush=True)


if __name__ == "__main__":
    main()
