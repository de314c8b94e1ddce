"""Every sample the simulator records, as the ROS 1 message ``simulate --live`` publishes: through
genpy's serialisation and back, field for field (in a subprocess, so that this test session never
sees Debian's packages)."""

from __future__ import annotations

import subprocess
import sys

SERIALISED = """
import io
import numpy as np
from vinenav.ros1 import ensure_ros_python
ensure_ros_python()
from vinenav.ros1 import messages
from vinenav.types import (CameraInfoSample, ImageSample, ImuSample, JointStateSample,
                           LaserScanSample, NavSatFixSample, OdometrySample, StaticTransform)

def wire(msg):
    buffer = io.BytesIO()
    msg.serialize(buffer)
    out = type(msg)()
    out.deserialize(buffer.getvalue())
    return out

rng = np.random.default_rng(3)
A = rng.normal(size=(6, 6))
stamp = 12.345678901
q = np.array([0.1, 0.2, 0.3, 0.927])
imu = ImuSample(stamp, "imu_link", q / np.linalg.norm(q), np.eye(3) * 1e-4, rng.normal(size=3),
                np.eye(3) * 2e-4, rng.normal(size=3), np.eye(3) * 3e-4)
back = messages.sample_from_message("imu", wire(messages.message_from_sample(imu)))
assert back.stamp_s == stamp and back.frame_id == "imu_link"
for name in ("quat_xyzw", "orientation_cov", "angular_velocity", "linear_acceleration_cov"):
    np.testing.assert_array_equal(getattr(back, name), getattr(imu, name))

odom = OdometrySample(stamp, "map", "base_link", rng.normal(size=3), imu.quat_xyzw, A @ A.T,
                      rng.normal(size=3), rng.normal(size=3), np.zeros((6, 6)))
back = messages.sample_from_message("odom", wire(messages.message_from_sample(odom)))
for name in ("position_xyz", "quat_xyzw", "pose_cov", "linear_velocity", "angular_velocity"):
    np.testing.assert_array_equal(getattr(back, name), getattr(odom, name))
assert (back.frame_id, back.child_frame_id) == ("map", "base_link")

joints = JointStateSample(stamp, ("front_left_wheel", "rear_left_wheel"), rng.normal(size=2),
                          rng.normal(size=2))
back = messages.sample_from_message("joint_state", wire(messages.message_from_sample(joints)))
assert back.names == joints.names and back.stamp_s == stamp
np.testing.assert_array_equal(back.positions_rad, joints.positions_rad)
np.testing.assert_array_equal(back.velocities_rad_s, joints.velocities_rad_s)

fix = NavSatFixSample(stamp, "gps_link", 37.9588, 23.9167, 150.9, 2, np.diag([4e-4, 4e-4, 1.6e-3]),
                      2, fix_quality=5)
msg = wire(messages.message_from_sample(fix))
assert msg.status.status == 2 and msg.status.service == 1  # RTK float: status 2, as in the bag
back = messages.sample_from_message("navsatfix", msg)
assert (back.latitude_deg, back.longitude_deg, back.altitude_m) == (37.9588, 23.9167, 150.9)
assert back.fix_quality is None and back.cov_type == 2
np.testing.assert_array_equal(back.position_cov, fix.position_cov)

scan = LaserScanSample(stamp, "laser", -1.5, 0.01, 0.1, 30.0, rng.uniform(0, 30, 301),
                       rng.uniform(0, 1, 301), 0.0, 0.04)
msg = wire(messages.message_from_sample(scan))
np.testing.assert_array_equal(np.asarray(msg.ranges, np.float32), scan.ranges_m.astype(np.float32))
assert abs(msg.angle_max - (-1.5 + 300 * 0.01)) < 1e-6 and msg.scan_time == np.float32(0.04)

K = np.array([[600.0, 0, 320], [0, 600, 240], [0, 0, 1]])
info = CameraInfoSample(stamp, "camera_optical", 640, 480, K, np.zeros(5))
msg = wire(messages.message_from_sample(info))
assert (msg.width, msg.height, msg.distortion_model) == (640, 480, "plumb_bob")
np.testing.assert_array_equal(np.reshape(msg.K, (3, 3)), K)
np.testing.assert_array_equal(np.reshape(msg.P, (3, 4))[:, :3], K)
back = messages.sample_from_message("camera_info", msg)  # (what the node's visual odometry reads)
assert (back.width, back.height, back.frame_id, back.stamp_s) == (640, 480, "camera_optical", stamp)
np.testing.assert_array_equal(back.K, K)

for encoding, pixels in (("rgb8", rng.integers(0, 255, (4, 5, 3), dtype=np.uint8)),
                         ("16UC1", rng.integers(0, 65535, (4, 5), dtype=np.uint16))):
    msg = wire(messages.message_from_sample(ImageSample(stamp, "camera_optical", encoding, pixels)))
    assert (msg.height, msg.width, msg.encoding) == (4, 5, encoding)
    assert msg.step == 5 * pixels.itemsize * (3 if pixels.ndim == 3 else 1)
    decoded = np.frombuffer(msg.data, pixels.dtype).reshape(pixels.shape)
    np.testing.assert_array_equal(decoded, pixels)
    back = messages.sample_from_message("image", msg)
    assert (back.encoding, back.stamp_s, back.data.dtype) == (encoding, stamp, pixels.dtype)
    np.testing.assert_array_equal(back.data, pixels)
try:
    yuv = messages.MESSAGE_CLASSES["image"](encoding="yuv422", height=2, width=2, step=4,
                                            data=bytes(8))
    messages.sample_from_message("image", wire(yuv))
except Exception as exc:
    assert type(exc).__name__ == "InputError" and "yuv422" in str(exc), exc
else:
    raise AssertionError("an unknown encoding converted")

mount = StaticTransform("base_link", "imu_link", np.array([0.1, 0.0, 0.3]), imu.quat_xyzw)
(tf,) = messages.transforms_from_message(wire(messages.static_tf_message([mount], 0.0)))
assert (tf.parent_frame, tf.child_frame, tf.stamp_s) == ("base_link", "imu_link", 0.0)
np.testing.assert_array_equal(tf.translation_xyz, mount.translation_xyz)
assert messages.clock_message(stamp).clock.to_nsec() == 12345678901
try:
    messages.message_from_sample(object())
except Exception as exc:
    assert type(exc).__name__ == "InputError" and "cannot write a object" in str(exc), exc
else:
    raise AssertionError("an unknown sample converted")
print("ok")
"""


def test_simulator_samples_survive_the_wire(ros1):
    out = subprocess.run(
        [sys.executable, "-c", SERIALISED], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
