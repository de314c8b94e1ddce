"""The ROS 1 adapter: the streaming core as a node (``vinenav node``) and the simulator's
publisher (``vinenav simulate --live``).

:mod:`vinenav.ros1.node` and :mod:`vinenav.ros1.live` are the only modules of vinenav that import
``rospy``; :mod:`vinenav.ros1.messages` converts ROS 1 messages to and from :mod:`vinenav.types`.
Only the ``node`` command and ``simulate --live`` import this package, inside the command, so
every other command runs on a machine without ROS. ROS 1's Python packages come from Debian
(``scripts/install_ros1.sh``); :func:`ensure_ros_python` makes them importable from the venv.
"""

from __future__ import annotations

import importlib.util
import os
import sys

from vinenav.errors import VinenavError

ROS_PYTHON_ENV = "VINENAV_ROS1_PYTHONPATH"
"""Environment variable naming the folder of ROS 1's Python packages (default Debian's)."""
DEBIAN_DIST_PACKAGES = "/usr/lib/python3/dist-packages"


class Ros1UnavailableError(VinenavError, RuntimeError):
    """``rospy`` cannot be imported (ROS 1 is not installed)."""


def ensure_ros_python() -> None:
    """Make ``rospy`` and the ROS message packages importable, or raise.

    When the running interpreter cannot import ``rospy``, the folder of ``$VINENAV_ROS1_PYTHONPATH``
    (default ``/usr/lib/python3/dist-packages``) is appended to ``sys.path``: after the venv's
    own packages, so their versions (numpy, yaml…) still win over Debian's copies.

    Raises:
        Ros1UnavailableError: ``rospy`` is still not importable.
    """
    if importlib.util.find_spec("rospy") is not None:
        return
    folder = os.environ.get(ROS_PYTHON_ENV, DEBIAN_DIST_PACKAGES)
    if folder not in sys.path:
        sys.path.append(folder)
    if importlib.util.find_spec("rospy") is None:
        raise Ros1UnavailableError(
            f"ROS 1 (rospy) is not installed in {folder}: run scripts/install_ros1.sh, or set "
            f"{ROS_PYTHON_ENV} to the folder holding rospy"
        )
