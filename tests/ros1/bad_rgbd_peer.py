"""A live peer of ``vinenav node --vo-params`` (run with Debian's python3 and rospy): bad camera
input, then good, while it listens.

At 10 Hz of wall time: 10 frames whose CameraInfo has zero intrinsics; 10 frames with a usable
CameraInfo but a depth image of another size; one colour image in an encoding the node cannot
read (``yuv422``); then 20 good frames (a still camera looking at a random texture 2 m away).
Prints one JSON line: how many ``odometry/vo`` messages arrived and the last ``/diagnostics``
values of the node's visual odometry.
"""

from __future__ import annotations

import json
import random
import struct
import time

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image

WIDTH, HEIGHT = 160, 120
received = {"odometry": 0}
diagnostics: dict[str, str] = {}


def on_odometry(msg: Odometry) -> None:
    received["odometry"] += 1


def on_diagnostics(msg: DiagnosticArray) -> None:
    for status in msg.status:
        if status.name.endswith("visual odometry"):
            diagnostics.update({kv.key: kv.value for kv in status.values})


def camera_info(stamp: rospy.Time, f: float) -> CameraInfo:
    msg = CameraInfo()
    msg.header.stamp, msg.header.frame_id = stamp, "camera_color_optical_frame"
    msg.width, msg.height, msg.distortion_model = WIDTH, HEIGHT, "plumb_bob"
    msg.D = [0.0] * 5
    msg.K = [f, 0.0, WIDTH / 2.0, 0.0, f, HEIGHT / 2.0, 0.0, 0.0, 1.0 if f else 0.0]
    return msg


def image(stamp: rospy.Time, encoding: str, width: int, height: int, data: bytes) -> Image:
    msg = Image()
    msg.header.stamp, msg.header.frame_id = stamp, "camera_color_optical_frame"
    msg.width, msg.height, msg.encoding = width, height, encoding
    msg.step = len(data) // height
    msg.data = data
    return msg


def main() -> None:
    rospy.init_node("bad_rgbd_peer")
    info_pub = rospy.Publisher("/camera/color/camera_info", CameraInfo, queue_size=10)
    colour_pub = rospy.Publisher("/camera/color/image_raw", Image, queue_size=10)
    depth_pub = rospy.Publisher("/camera/aligned_depth_to_color/image_raw", Image, queue_size=10)
    rospy.Subscriber("odometry/vo", Odometry, on_odometry)
    rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics)
    while min(p.get_num_connections() for p in (info_pub, colour_pub, depth_pub)) == 0:
        time.sleep(0.05)
    rng = random.Random(5)
    grey = bytes(rng.getrandbits(8) for _ in range(WIDTH * HEIGHT))
    rgb = bytes(v for g in grey for v in (g, g, g))
    depth = struct.pack("<H", 2000) * (WIDTH * HEIGHT)
    short_depth = struct.pack("<H", 2000) * (WIDTH * (HEIGHT - 8))
    rate = rospy.Rate(10)
    plan = ["zero_k"] * 10 + ["small_depth"] * 10 + ["yuv"] + ["good"] * 20
    for step in plan:
        now = rospy.Time.now()
        info_pub.publish(camera_info(now, 0.0 if step == "zero_k" else 150.0))
        if step == "yuv":
            colour_pub.publish(image(now, "yuv422", WIDTH, HEIGHT, grey * 2))
        else:
            colour_pub.publish(image(now, "rgb8", WIDTH, HEIGHT, rgb))
            if step == "small_depth":
                depth_pub.publish(image(now, "16UC1", WIDTH, HEIGHT - 8, short_depth))
            else:
                depth_pub.publish(image(now, "16UC1", WIDTH, HEIGHT, depth))
        rate.sleep()
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and int(diagnostics.get("tracked", 0)) < 20:
        time.sleep(0.1)
    time.sleep(1.2)  # (one more diagnostics report)
    print(json.dumps({**received, "diagnostics": diagnostics}), flush=True)


if __name__ == "__main__":
    main()
