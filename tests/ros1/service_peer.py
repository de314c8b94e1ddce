"""A client of robot_localization's services (run with Debian's python3 and rospy, and
robot_localization's own generated service classes on ``PYTHONPATH``): drives one or more filter
nodes at once with the same wheel odometry and the same service calls, and records their output.

Usage: service_peer.py SCENARIO NS [NS...], each NS the namespace of one filter node and its
private name, ``/vn/loc`` (its services: NS's parent ``set_pose``, ``NS/toggle``, ``NS/enable``;
its output ``odometry/filtered`` in the parent namespace). ``/odom`` is published at 50 Hz of
wall time (twist only, ``vx`` as the scenario says). Scenarios (wall seconds from the start):

* ``switch``: vx 1 m/s, but 0 from 2 s to 3 s; at 2.2 s ``set_pose`` (10, -5) m, yaw 0.5 rad;
  at 3.5 s ``toggle`` off (twice), at 5 s ``toggle`` on; at 6.5 s ``enable`` (the filter already
  is); the end at 7 s.
* ``disabled``: vx 1 m/s throughout; at 2 s ``enable``, at 2.5 s ``enable`` again; the end at 3.5 s.

Prints one JSON line: per NS, its outputs (wall s, stamp s, x, y, yaw), the service responses
and the last /diagnostics values of its filter; and the scenario's event times.
"""

from __future__ import annotations

import json
import math
import sys
import time

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from robot_localization.srv import SetPose, ToggleFilterProcessing
from std_srvs.srv import Empty

SCENARIO, NAMESPACES = sys.argv[1], sys.argv[2:]
t0 = time.monotonic()
outputs: dict[str, list[list[float]]] = {ns: [] for ns in NAMESPACES}
responses: dict[str, list[object]] = {ns: [] for ns in NAMESPACES}
diagnostics: dict[str, dict[str, str]] = {}
events: dict[str, float] = {}


def now_s() -> float:
    return time.monotonic() - t0


def parent(ns: str) -> str:
    return ns.rsplit("/", 1)[0] + "/"


def on_filtered(msg: Odometry, ns: str) -> None:
    q = msg.pose.pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    p = msg.pose.pose.position
    outputs[ns].append([now_s(), msg.header.stamp.to_sec(), p.x, p.y, yaw])


def on_diagnostics(msg: DiagnosticArray) -> None:
    for status in msg.status:
        diagnostics[status.name] = {kv.key: kv.value for kv in status.values}


def odometry(vx: float) -> Odometry:
    msg = Odometry()
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = (
        rospy.Time.now(),
        "odom",
        "base_link",
    )
    msg.twist.twist.linear.x = vx
    msg.twist.covariance = [0.01 if i % 7 == 0 else 0.0 for i in range(36)]
    msg.pose.pose.orientation.w = 1.0
    return msg


def set_pose_request() -> PoseWithCovarianceStamped:
    msg = PoseWithCovarianceStamped()
    msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "odom"
    msg.pose.pose.position.x, msg.pose.pose.position.y = 10.0, -5.0
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(0.25), math.cos(0.25)
    msg.pose.covariance = [0.01 if i % 7 == 0 else 0.0 for i in range(36)]
    return msg


rospy.init_node("service_peer", disable_signals=True)
pub = rospy.Publisher("/odom", Odometry, queue_size=10, tcp_nodelay=True)
subs = [rospy.Subscriber(parent(ns) + "odometry/filtered", Odometry, on_filtered, ns)
        for ns in NAMESPACES]  # fmt: skip
subs.append(rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics))
clients = {}
for ns in NAMESPACES:
    for name in (parent(ns) + "set_pose", ns + "/toggle", ns + "/enable"):
        rospy.wait_for_service(name, timeout=60)
    clients[ns] = (
        rospy.ServiceProxy(parent(ns) + "set_pose", SetPose),
        rospy.ServiceProxy(ns + "/toggle", ToggleFilterProcessing),
        rospy.ServiceProxy(ns + "/enable", Empty),
    )
while pub.get_num_connections() < len(NAMESPACES):
    time.sleep(0.05)
time.sleep(0.5)

t0 = time.monotonic()
plan = (
    [(2.2, "set_pose"), (3.5, "toggle_off"), (5.0, "toggle_on"), (6.5, "enable"), (7.0, "end")]
    if SCENARIO == "switch"
    else [(2.0, "enable"), (2.5, "enable_again"), (3.5, "end")]
)
next_odom = 0.0
while plan:
    t = now_s()
    if t >= plan[0][0]:
        _, event = plan.pop(0)
        events[event] = now_s()
        for ns, (set_pose, toggle, enable) in clients.items():
            if event == "set_pose":
                responses[ns].append(str(set_pose(set_pose_request())).strip() or "empty")
            elif event == "toggle_off":
                responses[ns] += [toggle(False).status, toggle(False).status]
            elif event == "toggle_on":
                responses[ns].append(toggle(True).status)
            elif event.startswith("enable"):
                responses[ns].append(str(enable()).strip() or "empty")
        continue
    if t >= next_odom:
        moving = SCENARIO == "disabled" or not 2.0 <= t < 3.0
        pub.publish(odometry(1.0 if moving else 0.0))
        next_odom += 0.02
    time.sleep(0.002)
time.sleep(0.3)
print(json.dumps({"outputs": outputs, "responses": responses, "events": events,
                  "diagnostics": diagnostics}))  # fmt: skip
rospy.signal_shutdown("done")
