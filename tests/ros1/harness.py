"""A real ROS 1 master and nodes for the tests, each started on its own port and stopped by PID.

Every process is started in its own session (``start_new_session``) and stopped the way ROS stops
nodes: SIGINT to its PID, then SIGTERM, then SIGKILL to its process group (its id is its PID), so
nothing is left running whatever the test does.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import xmlrpc.client
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.io.rosbag.poses import read_pose_topic

STATIC_TF = ("base_link", "imu_link", "0", "-0.3", "0.52", "-1.570796327", "0", "1.570796327")
"""test2.bag's IMU mounting (as in test_cli_fuse.py): PARENT CHILD X Y Z YAW PITCH ROLL."""


def free_port() -> int:
    """A TCP port nobody listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class RosSystem:
    """A ROS master on a free port, and the processes started against it."""

    def __init__(self, log_dir: Path) -> None:
        self.port = free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.log_dir = log_dir
        self.env = {
            **os.environ,
            "ROS_MASTER_URI": self.uri,
            "ROS_HOSTNAME": "127.0.0.1",
            "ROS_HOME": str(log_dir),
            "ROS_LOG_DIR": str(log_dir),
            "PYTHONUNBUFFERED": "1",
        }
        self.env.pop("ROS_NAMESPACE", None)
        self.processes: list[subprocess.Popen[bytes]] = []
        self.master = xmlrpc.client.ServerProxy(self.uri)

    def start(
        self, name: str, args: Sequence[str], env: Mapping[str, str] | None = None
    ) -> subprocess.Popen[bytes]:
        """Start ``args`` with its output in ``log_dir/name.log``."""
        with (self.log_dir / f"{name}.log").open("wb") as log:
            proc = subprocess.Popen(
                list(args),
                env={**self.env, **(env or {})},
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        self.processes.append(proc)
        return proc

    def log(self, name: str) -> str:
        return (self.log_dir / f"{name}.log").read_text(errors="replace")

    def wait_for_master(self, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                self.master.getSystemState("/test")
                return
            except OSError:
                time.sleep(0.1)
        raise RuntimeError(f"no ROS master on {self.uri}:\n{self.log('roscore')}")

    def set_param(self, key: str, value: Any) -> None:
        code, message, _ = self.master.setParam("/test", key, value)
        if code != 1:
            raise RuntimeError(f"setParam {key}: {message}")

    def wait_for_subscriber(self, topic: str, node: str, timeout_s: float = 30.0) -> None:
        """Until ``node`` subscribes to ``topic``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            _, _, (_, subscribers, _) = self.master.getSystemState("/test")
            if any(t == topic and node in nodes for t, nodes in subscribers):
                return
            time.sleep(0.1)
        raise RuntimeError(f"{node} never subscribed to {topic}")

    def wait_for_publisher(self, topic: str, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            _, _, (publishers, _, _) = self.master.getSystemState("/test")
            if any(t == topic for t, _ in publishers):
                return
            time.sleep(0.1)
        raise RuntimeError(f"nobody published {topic}")

    def wait_for_log(self, name: str, text: str, timeout_s: float = 60.0) -> None:
        """Until ``text`` appears in the output of process ``name``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if text in self.log(name):
                return
            time.sleep(0.05)
        raise RuntimeError(f"{name} never said {text!r}:\n{self.log(name)}")

    def registrations_of(self, node: str) -> list[str]:
        """The topics and services ``node`` is still registered with at the master."""
        _, _, state = self.master.getSystemState("/test")
        return [name for kind in state for name, nodes in kind if node in nodes]

    @staticmethod
    def stop(
        proc: subprocess.Popen[bytes], sig: int = signal.SIGINT, timeout_s: float = 20.0
    ) -> int:
        """Stop one process by its PID (then its group, by id, if it does not end)."""
        if proc.poll() is None:
            proc.send_signal(sig)
            try:
                proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGTERM)
                try:
                    proc.wait(5)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
        return int(proc.returncode)

    def stop_all(self) -> None:
        for proc in reversed(self.processes):
            self.stop(proc)


@contextmanager
def ros_system(log_dir: Path) -> Iterator[RosSystem]:
    """A running ``roscore`` on its own port; every process of the system stopped at the end."""
    system = RosSystem(log_dir)
    system.start("roscore", ["roscore", "-p", str(system.port)])
    try:
        system.wait_for_master()
        yield system
    finally:
        system.stop_all()


def vinenav_node_args(*args: str) -> list[str]:
    """The command line of ``vinenav node`` in this interpreter."""
    return [sys.executable, "-m", "vinenav", "node", *args]


def rl_node_args(build_dir: Path, executable: str, *args: str) -> list[str]:
    """robot_localization's node from the oracle build (its devel space sourced, then exec'd)."""
    setup = build_dir / "devel" / "setup.bash"
    binary = build_dir / "devel" / "lib" / "robot_localization" / executable
    quoted = " ".join(f"'{a}'" for a in args)
    return ["bash", "-c", f"source '{setup}' && exec '{binary}' {quoted}"]


RL_SERVICES = ("SetPose", "ToggleFilterProcessing")
"""robot_localization's services that ``vinenav node`` offers too (with std_srvs/Empty)."""


def rl_service_classes(build_dir: Path, out_dir: Path) -> Path:
    """robot_localization's Python service classes, made from its own ``.srv`` files in the
    oracle build by the generator and arguments its catkin build uses (Debian's genpy; the
    oracle build makes only the C++ nodes). Returns the folder to put on ``PYTHONPATH``."""
    srv_dir = out_dir / "robot_localization" / "srv"
    gensrv = ["/usr/bin/python3", "/usr/lib/genpy/gensrv_py.py"]
    includes = [
        "-Igeometry_msgs:/usr/share/geometry_msgs/msg",
        "-Istd_msgs:/usr/share/std_msgs/msg",
    ]
    for name in RL_SERVICES:
        srv = build_dir / "src" / "robot_localization" / "srv" / f"{name}.srv"
        subprocess.run(
            [*gensrv, str(srv), *includes, "-p", "robot_localization", "-o", str(srv_dir)],
            check=True,
        )
    subprocess.run(
        [*gensrv, "--initpy", "-p", "robot_localization", "-o", str(srv_dir)], check=True
    )
    (out_dir / "robot_localization" / "__init__.py").touch()
    return out_dir


def static_tf_args() -> list[str]:
    return ["/usr/lib/tf2_ros/static_transform_publisher", *STATIC_TF[2:], *STATIC_TF[:2]]


def positions_by_stamp(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray]:
    """Stamps (s) and positions (m) of the ``nav_msgs/Odometry`` recorded on ``topic``."""
    traj = read_pose_topic(bag, topic)
    assert traj.stamps_s is not None
    return traj.stamps_s, traj.positions_xyz


def rmse_on_common_stamps(
    a: tuple[np.ndarray, np.ndarray],
    b: tuple[np.ndarray, np.ndarray],
    max_dt_s: float = 0.011,
    breaks_s: np.ndarray | None = None,
) -> tuple[float, int]:
    """Position RMSE (m, no alignment) over the stamps of ``a`` with a stamp of ``b`` within
    ``max_dt_s``, and how many pairs. With ``breaks_s`` (stamps of the measurements that make the
    estimate jump, e.g. GNSS fixes), a pair whose two stamps lie on either side of one is left
    out: it would compare the state before a correction with the state after it."""
    stamps_a, pos_a = a
    stamps_b, pos_b = b
    idx = np.clip(np.searchsorted(stamps_b, stamps_a), 1, len(stamps_b) - 1)
    left = stamps_a - stamps_b[idx - 1] < stamps_b[idx] - stamps_a
    nearest = np.where(left, idx - 1, idx)
    ok = np.abs(stamps_b[nearest] - stamps_a) <= max_dt_s
    if breaks_s is not None:
        lo = np.minimum(stamps_a, stamps_b[nearest])
        hi = np.maximum(stamps_a, stamps_b[nearest])
        ok &= np.searchsorted(breaks_s, lo, side="right") == np.searchsorted(breaks_s, hi, "right")
    diff = pos_a[ok] - pos_b[nearest[ok]]
    return float(np.sqrt(np.mean(np.sum(diff * diff, axis=1)))), int(ok.sum())
