"""The venv sees Debian's ROS 1 Python packages only in the node, and after its own."""

from __future__ import annotations

import subprocess
import sys


def test_ros_python_comes_after_the_venvs_packages(ros1):
    code = (
        "import sys, numpy, yaml; from vinenav.ros1 import ensure_ros_python; "
        "ensure_ros_python(); import rospy; "
        "print(numpy.__file__, yaml.__file__, rospy.__file__, sys.path[-1])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    numpy_file, yaml_file, rospy_file, last = out.stdout.split()
    assert numpy_file.startswith(sys.prefix) and yaml_file.startswith(sys.prefix)
    assert rospy_file.startswith("/usr/lib/python3/dist-packages")
    assert last == "/usr/lib/python3/dist-packages"


ROUND_TRIP = """
import numpy as np
from vinenav.ros1 import ensure_ros_python
ensure_ros_python()
from vinenav.fusion.localizer import FilteredState
from vinenav.ros1 import messages
from vinenav.stream.core import StampedTransform

rng = np.random.default_rng(7)
x = rng.normal(size=15)
x[3:6] = [0.1, -0.2, 2.5]
A = rng.normal(size=(15, 15))
state = FilteredState(1234.000000001, x, A @ A.T, "odom", "base_link")
msg = messages.odometry_message(state)
assert (msg.header.stamp.secs, msg.header.stamp.nsecs) == (1234, 1)
back = messages.sample_from_message("odom", msg)
assert back.stamp_s == state.stamp_s and back.frame_id == "odom"
np.testing.assert_allclose(back.position_xyz, x[0:3], rtol=0, atol=0)
np.testing.assert_allclose(back.quat_xyzw, state.quat_xyzw, rtol=0, atol=0)
np.testing.assert_allclose(back.linear_velocity, x[6:9], rtol=0, atol=0)
np.testing.assert_allclose(back.twist_cov, state.covariance[6:12, 6:12], rtol=0, atol=0)
tf = StampedTransform(5.5, "odom", "base_link", x[0:3], state.quat_xyzw)
(again,) = messages.transforms_from_message(messages.tf_message(tf))
assert (again.stamp_s, again.parent_frame, again.child_frame) == (5.5, "odom", "base_link")
np.testing.assert_allclose(again.translation_xyz, x[0:3], rtol=0, atol=0)
print("ok")
"""


def test_messages_round_trip_exactly(ros1):
    """vinenav types -> ROS 1 messages -> vinenav types, bit for bit (in a subprocess, so that
    this test session never sees Debian's packages)."""
    out = subprocess.run(
        [sys.executable, "-c", ROUND_TRIP], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
