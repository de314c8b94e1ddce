"""``vinenav node``'s checks that come before ROS starts: one line on stderr, exit code 2."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

GOOD = {
    "odom0": "/odom",
    "odom0_config": [False] * 6 + [True] * 6 + [False] * 3,
}


def node(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "vinenav", "node", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )


@pytest.mark.parametrize(
    ("params", "words", "message"),
    [
        ({**GOOD, "world_frame": "earth"}, [], "world_frame 'earth' must be map_frame"),
        ({**GOOD, "odom_frame": "base_link"}, [], "must be distinct"),
        ({"odom0_config": [True] * 15}, [], "not robot_localization filter parameters"),
        (GOOD, ["not_a_remap"], "unexpected argument 'not_a_remap'"),
        (GOOD, ["--static-tf", "a", "b", "1"], "--static-tf needs PARENT CHILD"),
    ],
)
def test_bad_setup_is_one_line_and_exit_2(tmp_path, params, words, message):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(params))
    result = node("--params", path, *words, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr


def test_publish_tf_false_allows_any_world_frame(tmp_path):
    from vinenav.pipeline.node import NodeRequest, prepare_node

    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump({**GOOD, "world_frame": "earth", "publish_tf": False}))
    setup = prepare_node(NodeRequest(path))
    (only,) = setup.filters
    assert only.publish_tf is False and only.world_frame == "earth"


def test_without_ros_the_node_command_says_so_in_one_line(tmp_path, monkeypatch):
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(GOOD))
    monkeypatch.setenv("VINENAV_ROS1_PYTHONPATH", str(tmp_path / "no_ros_here"))
    monkeypatch.setenv("PYTHONPATH", "")
    result = node("--params", path, cwd=tmp_path)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and "scripts/install_ros1.sh" in lines[0]
