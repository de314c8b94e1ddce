"""Runs ``vinenav node`` with a signal landing in the start-up window where the old node hung:
while the main thread holds the lock of rospy's XML-RPC proxy to the master (it holds it for every
call to the master, e.g. while it registers a subscriber). Usage: signal_window_peer.py SIGNUM
NODE_ARGS... (in the venv's interpreter; the node's output is this process's)."""

from __future__ import annotations

import os
import sys
import time

from vinenav.cli import main
from vinenav.ros1 import ensure_ros_python

ensure_ros_python()
import rosgraph  # noqa: E402
import rospy  # noqa: E402

import vinenav.ros1.node as node_module  # noqa: E402

SIGNUM = int(sys.argv[1])
build_node = node_module._Node.__init__


def build_with_a_signal_inside_the_master_lock(self: object, setup: object) -> None:
    proxy = rospy.core.xmlrpcapi(rosgraph.get_master_uri())
    with proxy._lock:
        os.kill(os.getpid(), SIGNUM)
        time.sleep(0.5)  # (a Python handler of the signal runs here, the lock held)
    build_node(self, setup)  # type: ignore[arg-type]


node_module._Node.__init__ = build_with_a_signal_inside_the_master_lock  # type: ignore[method-assign]
main(["node", *sys.argv[2:]])
