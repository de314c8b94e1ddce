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
