"""Fixtures of the live ROS 1 tests: ROS 1 itself, and the real robot_localization built from
../shared/oracles (its absence fails the test under CI, and skips it elsewhere)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.conftest import REPO_ROOT

ORACLE_SCRIPT = REPO_ROOT.parent / "shared" / "oracles" / "robot_localization" / "build.sh"


def _missing(message: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{message} (CI must have it)")
    pytest.skip(message)


@pytest.fixture(scope="session")
def ros1() -> None:
    """Debian's ROS 1 (``scripts/install_ros1.sh``, run by ``make test``)."""
    if shutil.which("roscore") is None or not Path("/usr/lib/python3/dist-packages/rospy").is_dir():
        _missing("ROS 1 is not installed: run scripts/install_ros1.sh")


@pytest.fixture(scope="session")
def rl_oracle(ros1: None) -> Path:
    """The build folder of the real robot_localization 2.7.5 (built once, ~7 min)."""
    if not ORACLE_SCRIPT.is_file():
        _missing(f"robot_localization oracle {ORACLE_SCRIPT} is absent")
    default = Path.home() / ".cache" / "vinenav" / "rl-oracle"
    build_dir = Path(os.environ.get("VINENAV_RL_ORACLE", default))
    result = subprocess.run(
        ["bash", str(ORACLE_SCRIPT), str(build_dir)], capture_output=True, text=True
    )
    if result.returncode != 0:
        pytest.fail(f"robot_localization oracle build failed:\n{result.stdout}\n{result.stderr}")
    return build_dir
