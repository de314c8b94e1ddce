"""Tests of vinenav.io.trajectories: TUM, KITTI and EuRoC files, format detection, writers."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vinenav.errors import InputError, NonUnitQuaternionWarning, RepeatedStampsWarning
from vinenav.io import trajectories
from vinenav.io.trajectories import (
    detect_format,
    read_euroc,
    read_kitti,
    read_trajectory,
    read_tum,
    write_kitti,
    write_tum,
)
from vinenav.types import Trajectory

# A comment line with leading blanks makes numpy's comment rule differ from ours, which sends
# reading down the line-by-line path; prefixing it checks both paths give the same answers.
SLOW_PATH_PREFIX = "   # indented comment\n"

TUM_HEADER = "# timestamp tx ty tz qx qy qz qw\n"
TUM_LINES = [
    "1.0 0.0 0.0 0.0 0.0 0.0 0.0 1.0",
    "2.0 1.0 0.0 0.0 0.0 0.0 0.0 1.0",
    "3.0 2.0 0.0 0.0 0.0 0.0 0.0 1.0",
    "4.0 3.0 0.0 0.0 0.0 0.0 0.0 1.0",
]


def write_text(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def tum_text(lines: list[str], slow: bool = False) -> str:
    """Header, data lines with a blank and a comment line between lines 2 and 3 of the data."""
    body = [*lines[:2], "", "# a comment", *lines[2:]]
    return (SLOW_PATH_PREFIX if slow else "") + TUM_HEADER + "\n".join(body) + "\n"


def random_trajectory(n: int, seed: int = 0, stamps: bool = True) -> Trajectory:
    rng = np.random.default_rng(seed)
    times = 1.6e9 + np.cumsum(rng.uniform(1e-3, 0.1, n)) if stamps else None
    positions = rng.normal(scale=100.0, size=(n, 3)) * 10.0 ** rng.integers(-8, 8, size=(n, 1))
    return Trajectory(times, positions, Rotation.random(n, random_state=seed).as_quat(), "rand")


def assert_input_error(
    excinfo: pytest.ExceptionInfo[InputError],
    path: Path,
    line: int | None,
    field: str | None,
    *fragments: str,
) -> None:
    """The error names the file, the line and the field, and its message holds ``fragments``."""
    error = excinfo.value
    text = str(error)
    assert error.path == str(path)
    assert error.line == line
    assert error.field == field
    assert path.name in text
    if line is not None:
        assert f"{path}:{line}:" in text
    if field is not None:
        assert f"field '{field}'" in text
    for fragment in fragments:
        assert fragment in text


# --- TUM -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("slow", [False, True])
def test_read_tum_values_name_and_separators(tmp_path: Path, slow: bool) -> None:
    text = (SLOW_PATH_PREFIX if slow else "") + (
        TUM_HEADER
        + "\n"
        + "1.5 1 2 3 0 0 0 2\n"
        + "  2.5,4,5,6, 0,0,1,0  \n"
        + "\t3.5\t7 , 8 ,9 0.5 0.5 0.5 0.5\n"
    )
    path = write_text(tmp_path / "run_01.txt", text)
    with pytest.warns(NonUnitQuaternionWarning) as caught:  # the norm-2 quaternion of line 3/4
        traj = read_tum(path)
    assert len(caught) == 1
    line = 4 if slow else 3
    assert f"{path}: 1 line(s) hold a quaternion" in str(caught[0].message)
    assert f"the worst 2 at line {line}; each is normalised" in str(caught[0].message)
    assert traj.name == "run_01"
    assert traj.frame_id == ""
    np.testing.assert_array_equal(traj.stamps_s, [1.5, 2.5, 3.5])
    np.testing.assert_array_equal(traj.positions_xyz, [[1, 2, 3], [4, 5, 6], [7, 8, 9]])
    np.testing.assert_array_equal(
        traj.quats_xyzw, [[0, 0, 0, 1], [0, 0, 1, 0], [0.5, 0.5, 0.5, 0.5]]
    )
    with pytest.warns(NonUnitQuaternionWarning):
        assert read_tum(tmp_path / "run_01.txt", name="est").name == "est"


def test_read_tum_fast_and_slow_paths_agree_bit_for_bit(tmp_path: Path) -> None:
    traj = random_trajectory(500, seed=3)
    write_tum(traj, tmp_path / "a.txt")
    text = (tmp_path / "a.txt").read_text()
    fast = read_tum(tmp_path / "a.txt")
    slow = read_tum(write_text(tmp_path / "b.txt", SLOW_PATH_PREFIX + text))
    np.testing.assert_array_equal(fast.stamps_s, slow.stamps_s)
    np.testing.assert_array_equal(fast.positions_xyz, slow.positions_xyz)
    np.testing.assert_array_equal(fast.quats_xyzw, slow.quats_xyzw)


def test_read_tum_drops_bom_and_reads_crlf(tmp_path: Path) -> None:
    path = tmp_path / "win.txt"
    path.write_bytes(("\ufeff" + TUM_HEADER + "\r\n".join(TUM_LINES) + "\r\n").encode("utf-8"))
    traj = read_tum(path)
    np.testing.assert_array_equal(traj.stamps_s, [1.0, 2.0, 3.0, 4.0])


@pytest.mark.parametrize("slow", [False, True])
@pytest.mark.parametrize(
    ("bad_line", "data_line", "field", "fragments"),
    [
        ("1.0 2.0 3.0 4.0 5.0", 3, "qy", ("expected 8 fields", "got 5")),
        ("3.0 2.0 0.0 0.0 0.0 0.0 0.0 1.0 9.0", 3, None, ("expected 8 fields", "got 9")),
        ("3.0 2.0 0.0 abc 0.0 0.0 0.0 1.0", 3, "tz", ("expected a number", "'abc'")),
        ("3.0 2.0 0.0 1e 0.0 0.0 0.0 1.0", 3, "tz", ("expected a number", "'1e'")),
        ("3.0 2.0 0.0 1_0 0.0 0.0 0.0 1.0", 3, "tz", ("expected a number", "'1_0'")),
        ("3.0 2.0 0.0 0.0 0.0 0.0 0.0 nan", 3, "qw", ("expected a finite number", "'nan'")),
        ("3.0 -inf 0.0 0.0 0.0 0.0 0.0 1.0", 3, "tx", ("expected a finite number", "'-inf'")),
        ("3.0 2.0 0.0 0.0 0.0 0.0 0.0 0.0", 3, "qx", ("quaternion (qx qy qz qw) is zero",)),
        ("3.0 2.0 0.0 0.0 0 0 0 1e-13", 3, "qx", ("is zero",)),
    ],
)
def test_read_tum_bad_line(
    tmp_path: Path,
    slow: bool,
    bad_line: str,
    data_line: int,
    field: str | None,
    fragments: tuple[str, ...],
) -> None:
    lines = list(TUM_LINES)
    lines[data_line - 1] = bad_line
    path = write_text(tmp_path / "bad.txt", tum_text(lines, slow))
    # header (1) + two data lines + blank + comment: data line 3 is file line 6
    expected_line = 6 + int(slow)
    with pytest.raises(InputError) as excinfo:
        read_tum(path)
    assert_input_error(excinfo, path, expected_line, field, *fragments)


@pytest.mark.parametrize("slow", [False, True])
def test_read_tum_unsorted_stamps_name_both_lines(tmp_path: Path, slow: bool) -> None:
    lines = list(TUM_LINES)
    lines[2] = "1.5 2.0 0.0 0.0 0.0 0.0 0.0 1.0"
    path = write_text(tmp_path / "order.txt", tum_text(lines, slow))
    with pytest.raises(InputError) as excinfo:
        read_tum(path)
    first = 6 + int(slow)
    assert_input_error(
        excinfo,
        path,
        first,
        "timestamp",
        "'1.5' is earlier than '2.0' at line " + str(first - 3),
        "time order",
    )


@pytest.mark.parametrize("slow", [False, True])
def test_read_tum_duplicate_stamp(tmp_path: Path, slow: bool) -> None:
    lines = [*TUM_LINES[:3], "3.00 3.0 0.0 0.0 0.0 0.0 0.0 1.0", "3.0 3.5 0.0 0.0 0.0 0.0 0.0 1.0"]
    path = write_text(tmp_path / "dup.txt", tum_text(lines, slow))
    with pytest.warns(RepeatedStampsWarning) as caught:
        traj = read_tum(path)
    assert len(caught) == 1  # one warning per file, however many repeats
    line = 7 + int(slow)
    assert str(caught[0].message) == (
        f"{path}: 2 repeated stamp(s), the first '3.00' at line {line}; each pose is kept and "
        "paired by nearest stamp as evo does"
    )
    assert len(traj) == len(lines) and list(traj.stamps_s[2:5]) == [3.0, 3.0, 3.0]


NO_POSES = {"empty": "", "blank": "\n\n", "header": TUM_HEADER, "comments": "# a\n   \n# b\n"}


@pytest.mark.parametrize("text", NO_POSES.values(), ids=NO_POSES.keys())
def test_read_tum_no_poses(tmp_path: Path, text: str) -> None:
    path = write_text(tmp_path / "empty.txt", text)
    with pytest.raises(InputError) as excinfo:
        read_tum(path)
    assert_input_error(excinfo, path, None, None, "no poses")


def test_read_tum_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(InputError) as excinfo:
        read_tum(tmp_path / "nope.txt")
    assert_input_error(excinfo, tmp_path / "nope.txt", None, None, "no such file")
    with pytest.raises(InputError) as excinfo:
        read_tum(tmp_path)
    assert_input_error(excinfo, tmp_path, None, None, "is a directory")


def test_read_tum_undecodable_bytes_are_located(tmp_path: Path) -> None:
    path = tmp_path / "binary.txt"
    path.write_bytes((TUM_HEADER + TUM_LINES[0] + "\n").encode() + b"2.0 \xff\xfe 0 0 0 0 0 1\n")
    with pytest.raises(InputError) as excinfo:
        read_tum(path)
    assert_input_error(excinfo, path, 3, "tx", "expected a number")


def test_tum_round_trip_is_exact(tmp_path: Path) -> None:
    traj = random_trajectory(1000)
    path = tmp_path / "out.txt"
    write_tum(traj, path)
    text = path.read_text()
    assert text.startswith("# timestamp tx ty tz qx qy qz qw\n")
    numbers = np.loadtxt(path)
    expected = np.column_stack((traj.stamps_s, traj.positions_xyz, traj.quats_xyzw))
    np.testing.assert_array_equal(numbers, expected)  # every float64 printed exactly
    back = read_tum(path)
    assert back.name == "out"
    np.testing.assert_array_equal(back.stamps_s, traj.stamps_s)
    np.testing.assert_array_equal(back.positions_xyz, traj.positions_xyz)
    # Trajectory renormalises unit quaternions on construction, which can move the last bit.
    np.testing.assert_allclose(back.quats_xyzw, traj.quats_xyzw, rtol=0, atol=4e-16)


def test_tum_numbers_are_shortest_repr(tmp_path: Path) -> None:
    traj = Trajectory(np.array([0.1, 1305031098.6659]), np.full((2, 3), 0.3), np.eye(4)[[3, 3]])
    write_tum(traj, tmp_path / "short.txt")
    lines = (tmp_path / "short.txt").read_text().splitlines()
    assert lines[1:] == [
        "0.1 0.3 0.3 0.3 0.0 0.0 0.0 1.0",
        "1305031098.6659 0.3 0.3 0.3 0.0 0.0 0.0 1.0",
    ]


def test_write_tum_needs_stamps_and_poses(tmp_path: Path) -> None:
    with pytest.raises(InputError) as excinfo:
        write_tum(random_trajectory(3, stamps=False), tmp_path / "x.txt")
    assert_input_error(excinfo, tmp_path / "x.txt", None, None, "no stamps")
    empty = Trajectory(np.empty(0), np.empty((0, 3)), np.empty((0, 4)), "none")
    with pytest.raises(InputError) as excinfo:
        write_tum(empty, tmp_path / "x.txt")
    assert_input_error(excinfo, tmp_path / "x.txt", None, None, "no poses")
    assert not (tmp_path / "x.txt").exists()


# --- writers: atomicity, inputs untouched, evo --------------------------------------------------


def test_writers_do_not_modify_their_input(tmp_path: Path) -> None:
    traj = random_trajectory(20)
    arrays = (traj.stamps_s, traj.positions_xyz, traj.quats_xyzw)
    copies = [a.copy() for a in arrays]
    for array in arrays:
        array.flags.writeable = False
    write_tum(traj, tmp_path / "a.txt")
    write_kitti(traj, tmp_path / "a.kitti")
    for array, copy in zip(arrays, copies, strict=True):
        np.testing.assert_array_equal(array, copy)


def test_write_replaces_existing_file_and_leaves_no_temp(tmp_path: Path) -> None:
    path = write_text(tmp_path / "traj.txt", "old\n")
    write_tum(random_trajectory(5), path)
    assert len(read_tum(path)) == 5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.txt"]


@pytest.mark.parametrize("error", [OSError(28, "No space left on device"), KeyboardInterrupt()])
def test_failed_write_keeps_target_and_removes_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, error: BaseException
) -> None:
    path = write_text(tmp_path / "traj.txt", "old content\n")

    def failing_fsync(fd: int) -> None:
        raise error

    monkeypatch.setattr(trajectories.os, "fsync", failing_fsync)
    expected = InputError if isinstance(error, OSError) else KeyboardInterrupt
    with pytest.raises(expected) as excinfo:
        write_tum(random_trajectory(5), path)
    if isinstance(error, OSError):
        assert "No space left on device" in str(excinfo.value)
        assert str(path) in str(excinfo.value)
    assert path.read_text() == "old content\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.txt"]


def test_write_into_missing_directory_creates_it(tmp_path: Path) -> None:
    path = tmp_path / "missing" / "traj.txt"
    traj = random_trajectory(2)
    write_kitti(traj, path)
    assert np.array_equal(read_kitti(path).positions_xyz, traj.positions_xyz)


def test_write_where_a_file_blocks_the_folder(tmp_path: Path) -> None:
    (tmp_path / "missing").write_text("a file, not a folder")
    path = tmp_path / "missing" / "traj.txt"
    with pytest.raises(InputError) as excinfo:
        write_kitti(random_trajectory(2), path)
    assert_input_error(excinfo, path, None, None, "cannot write")


def test_written_files_are_read_by_evo(tmp_path: Path) -> None:
    evo_traj = Path(sys.executable).with_name("evo_traj")  # evo runs only as its own program
    traj = random_trajectory(7)
    write_tum(traj, tmp_path / "est.tum")
    write_kitti(traj, tmp_path / "est.kitti")
    for fmt, name in [("tum", "est.tum"), ("kitti", "est.kitti")]:
        result = subprocess.run(
            [str(evo_traj), fmt, name, "--no_warnings"],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            check=False,
            env={**os.environ, "MPLBACKEND": "Agg"},
        )
        assert result.returncode == 0, result.stderr
        assert re.search(r"\b7 poses\b", result.stdout), result.stdout


# --- KITTI ---------------------------------------------------------------------------------------


def kitti_line(rotation: np.ndarray, translation: tuple[float, float, float]) -> str:
    matrix = np.column_stack((rotation, translation))
    return " ".join(map(repr, matrix.ravel().tolist()))


def test_read_kitti_values_without_times(tmp_path: Path) -> None:
    rz = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    text = kitti_line(np.eye(3), (1.0, 2.0, 3.0)) + "\n" + kitti_line(rz, (4.0, 5.0, 6.0)) + "\n"
    traj = read_kitti(write_text(tmp_path / "00.txt", text))
    assert traj.stamps_s is None
    assert traj.name == "00"
    np.testing.assert_array_equal(traj.positions_xyz, [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_allclose(
        traj.quats_xyzw, [[0, 0, 0, 1], [0, 0, np.sqrt(0.5), np.sqrt(0.5)]], atol=1e-15
    )


def test_read_kitti_with_times_file(tmp_path: Path) -> None:
    text = "\n".join(kitti_line(np.eye(3), (float(i), 0.0, 0.0)) for i in range(3)) + "\n"
    poses = write_text(tmp_path / "poses.txt", text)
    times = write_text(tmp_path / "times.txt", "0.000000e+00\n1.036300e-01\n2.072280e-01\n")
    traj = read_kitti(poses, times_path=times)
    np.testing.assert_array_equal(traj.stamps_s, [0.0, 0.10363, 0.207228])
    same = read_trajectory(poses, times_path=times)
    np.testing.assert_array_equal(same.stamps_s, traj.stamps_s)


@pytest.mark.parametrize(
    ("times", "line", "fragments"),
    [
        ("0.0\n0.1\n", None, ("expected 3 stamps", "poses.txt", "got 2")),
        ("0.0\n0.1\n0.2\n\n0.3\n", 5, ("expected 3 stamps", "got 4")),
        ("0.0\n0.2\n0.1\n", 3, ("'0.1' is earlier than '0.2' at line 2",)),
        ("0.0\n0.1\nx\n", 3, ("expected a number", "'x'")),
        ("0.0\n0.1 0.2\n0.3\n", 2, ("expected 1 field (timestamp), got 2",)),
    ],
)
def test_read_kitti_bad_times_file(
    tmp_path: Path, times: str, line: int | None, fragments: tuple[str, ...]
) -> None:
    text = "\n".join(kitti_line(np.eye(3), (float(i), 0.0, 0.0)) for i in range(3)) + "\n"
    poses = write_text(tmp_path / "poses.txt", text)
    times_path = write_text(tmp_path / "times.txt", times)
    field = None if "expected 1 field" in fragments[0] else "timestamp"
    with pytest.raises(InputError) as excinfo:
        read_kitti(poses, times_path=times_path)
    assert_input_error(excinfo, times_path, line, field, *fragments)


@pytest.mark.parametrize("slow", [False, True])
@pytest.mark.parametrize(
    ("bad_line", "field", "fragments"),
    [
        ("1 0 0 1 0 1 0 2 0 0 1", "tz", ("expected 12 fields", "got 11")),
        ("1 0 0 1 0 one 0 2 0 0 1 3", "r22", ("expected a number", "'one'")),
        ("1 0 0 1 0 1 0 2 0 0 1 nan", "tz", ("expected a finite number",)),
        ("0 0 0 1 0 0 0 2 0 0 0 3", "r11", ("determinant 0",)),
        ("-1 0 0 1 0 1 0 2 0 0 1 3", "r11", ("determinant -1",)),
    ],
)
def test_read_kitti_bad_line(
    tmp_path: Path, slow: bool, bad_line: str, field: str, fragments: tuple[str, ...]
) -> None:
    good = kitti_line(np.eye(3), (0.0, 0.0, 0.0))
    text = (SLOW_PATH_PREFIX if slow else "") + f"{good}\n\n{good}\n{bad_line}\n{good}\n"
    path = write_text(tmp_path / "kitti.txt", text)
    with pytest.raises(InputError) as excinfo:
        read_kitti(path)
    assert_input_error(excinfo, path, 4 + int(slow), field, *fragments)


def test_kitti_round_trip_is_exact(tmp_path: Path) -> None:
    traj = random_trajectory(300, seed=5)
    path = tmp_path / "out.kitti"
    write_kitti(traj, path)
    numbers = np.loadtxt(path)
    np.testing.assert_array_equal(numbers, traj.poses[:, :3, :].reshape(-1, 12))
    back = read_kitti(path)
    assert back.stamps_s is None
    np.testing.assert_array_equal(back.positions_xyz, traj.positions_xyz)
    np.testing.assert_allclose(back.rotations, traj.rotations, rtol=0, atol=1e-15)


# --- EuRoC ---------------------------------------------------------------------------------------

EUROC_HEADER = (
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
    "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
    "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
    "b_a_RS_S_z [m s^-2]\n"
)
EUROC_LINES = [
    "1403636579758555392,4.688319,-1.786938,0.783338,0.534108,-0.153029,-0.827383,-0.082152,"
    "-0.027876,0.033207,0.800006,-0.003172,0.021267,0.078502,-0.025266,0.136696,0.075593",
    "1403636579763555584,4.688177,-1.786770,0.787995,0.534005,-0.153076,-0.827415,-0.082292,"
    "-0.030226,0.034216,0.805549,-0.003172,0.021267,0.078502,-0.025266,0.136696,0.075593",
    "1403636579768555520,4.688028,-1.786598,0.792680,0.533920,-0.153096,-0.827461,-0.082385,"
    "-0.032052,0.034954,0.811410,-0.003172,0.021267,0.078502,-0.025266,0.136696,0.075593",
]


@pytest.mark.parametrize("slow", [False, True])
def test_read_euroc_values(tmp_path: Path, slow: bool) -> None:
    # a line of blanks is skipped by us but not by numpy's CSV mode: the line-by-line path
    text = EUROC_HEADER + "\n".join(EUROC_LINES) + ("\n   \n" if slow else "\n")
    traj = read_euroc(write_text(tmp_path / "data.csv", text))
    assert traj.name == "data"
    stamps = [int(line.split(",")[0]) / 1e9 for line in EUROC_LINES]
    np.testing.assert_array_equal(traj.stamps_s, stamps)
    np.testing.assert_array_equal(traj.positions_xyz[0], [4.688319, -1.786938, 0.783338])
    q = np.array([-0.153029, -0.827383, -0.082152, 0.534108])
    np.testing.assert_allclose(traj.quats_xyzw[0], q / np.linalg.norm(q), rtol=0, atol=1e-16)


def test_read_euroc_stamps_equal_integer_division(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    stamps_ns = np.sort(rng.integers(1_400_000_000 * 10**9, 1_800_000_000 * 10**9, 2000))
    stamps_ns = np.unique(stamps_ns // 1000) * 1000  # distinct after conversion to seconds
    lines = [f"{int(ns)},0,0,0,1,0,0,0" for ns in stamps_ns]
    path = write_text(tmp_path / "gt.csv", "#timestamp\n" + "\n".join(lines) + "\n")
    expected = [int(ns) / 1e9 for ns in stamps_ns]
    np.testing.assert_array_equal(read_euroc(path).stamps_s, expected)
    slow = write_text(tmp_path / "gt_slow.csv", "  \n" + path.read_text())
    np.testing.assert_array_equal(read_euroc(slow).stamps_s, expected)


@pytest.mark.parametrize("slow", [False, True])
@pytest.mark.parametrize(
    ("bad_line", "field", "fragments"),
    [
        ("1403636579768555520,4.6,-1.7,0.7,0.5,-0.1,-0.8", "q_RS_z", ("at least 8", "got 7")),
        ("1403636579768555520,four,-1.7,0.7,0.5,-0.1,-0.8,0.0", "p_RS_R_x", ("'four'",)),
        ("1403636579768555520,4.6,,0.7,0.5,-0.1,-0.8,0.0", "p_RS_R_y", ("an empty field",)),
        ("1403636579.768555520,4.6,-1.7,0.7,0.5,-0.1,-0.8,0.0", "timestamp", ("integer",)),
        ("1403636579768555520,4.6,-1.7,inf,0.5,-0.1,-0.8,0.0", "p_RS_R_z", ("finite",)),
        ("1403636579768555520,4.6,-1.7,0.7,0,0,0,0", "q_RS_w", ("quaternion", "is zero")),
        ("1403636579758555392,4.6,-1.7,0.7,0.5,-0.1,-0.8,0.0", "timestamp", ("earlier than",)),
    ],
)
def test_read_euroc_bad_line(
    tmp_path: Path, slow: bool, bad_line: str, field: str, fragments: tuple[str, ...]
) -> None:
    text = EUROC_HEADER + EUROC_LINES[0] + "\n" + EUROC_LINES[1] + "\n" + bad_line + "\n"
    path = write_text(tmp_path / "gt.csv", text + (" \n" if slow else ""))
    with warnings.catch_warnings():  # the lines' quaternions are not unit (norm 0.95)
        warnings.simplefilter("ignore", NonUnitQuaternionWarning)
        with pytest.raises(InputError) as excinfo:
            read_euroc(path)
    assert_input_error(excinfo, path, 4, field, *fragments)


# --- detection and dispatch ----------------------------------------------------------------------


def test_detect_format(tmp_path: Path) -> None:
    tum = write_text(tmp_path / "a.txt", TUM_HEADER + "\n" + TUM_LINES[0] + "\n")
    kitti = write_text(tmp_path / "b.txt", "# c\n" + kitti_line(np.eye(3), (0, 0, 0)) + "\n")
    commas = write_text(tmp_path / "c", "1,2,3,4,5,6,7,8\n")
    assert detect_format(tum) == "tum"
    assert detect_format(kitti) == "kitti"
    assert detect_format(commas) == "tum"
    assert detect_format(tmp_path / "gt.csv") == "euroc"
    for name in ["x.bag", "x.mcap", "x.db3", "X.BAG"]:
        assert detect_format(tmp_path / name) == "bag"
    bag_dir = tmp_path / "rosbag2"
    bag_dir.mkdir()
    write_text(bag_dir / "metadata.yaml", "rosbag2_bagfile_information: {}\n")
    assert detect_format(bag_dir) == "bag"


def test_detect_format_errors(tmp_path: Path) -> None:
    path = write_text(tmp_path / "five.txt", "# header\n\n1 2 3 4 5\n")
    with pytest.raises(InputError) as excinfo:
        detect_format(path)
    assert_input_error(excinfo, path, 3, None, "expected 8 fields", "12", "got 5")
    empty = write_text(tmp_path / "empty.txt", "# nothing\n")
    with pytest.raises(InputError) as excinfo:
        detect_format(empty)
    assert_input_error(excinfo, empty, None, None, "no poses")
    with pytest.raises(InputError) as excinfo:
        detect_format(tmp_path / "missing.txt")
    assert_input_error(excinfo, tmp_path / "missing.txt", None, None, "no such file")
    with pytest.raises(InputError) as excinfo:
        read_trajectory(tmp_path)
    assert_input_error(excinfo, tmp_path, None, None, "directory without metadata.yaml")


def test_read_trajectory_dispatch_and_options(tmp_path: Path) -> None:
    tum = write_text(tmp_path / "a.txt", TUM_HEADER + "\n".join(TUM_LINES) + "\n")
    assert len(read_trajectory(tum)) == 4
    assert read_trajectory(tum, "tum", topic="/ignored", name="n").name == "n"
    euroc = write_text(tmp_path / "gt.csv", EUROC_HEADER + "\n".join(EUROC_LINES) + "\n")
    assert len(read_trajectory(euroc)) == 3
    with pytest.raises(InputError) as excinfo:
        read_trajectory(tum, "kitti")
    assert_input_error(excinfo, tum, 2, "r31", "expected 12 fields", "got 8")
    with pytest.raises(InputError) as excinfo:
        read_trajectory(tum, "csv")
    assert_input_error(excinfo, tum, None, None, "unknown format 'csv'", "tum, kitti, euroc, bag")
    with pytest.raises(InputError) as excinfo:
        read_trajectory(tum, times_path=tmp_path / "times.txt")
    assert_input_error(excinfo, tum, None, None, "only applies to KITTI")


# --- real data -----------------------------------------------------------------------------------


def count_data_lines(path: Path) -> int:
    return sum(
        1 for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")
    )


def test_real_tum_ground_truth(test_data: Path) -> None:
    path = test_data / "tum_freiburg1_xyz" / "freiburg1_xyz-groundtruth.txt"
    assert count_data_lines(path) == 3000
    traj = read_trajectory(path)
    assert detect_format(path) == "tum"
    assert len(traj) == 3000
    assert traj.name == "freiburg1_xyz-groundtruth"
    assert traj.stamps_s is not None
    assert traj.stamps_s[0] == 1305031098.6659
    np.testing.assert_array_equal(traj.positions_xyz[0], [1.3563, 0.6305, 1.6380])
    q = np.array([0.6132, 0.5962, -0.3311, -0.3986])
    np.testing.assert_allclose(traj.quats_xyzw[0], q / np.linalg.norm(q), rtol=0, atol=1e-16)


def test_real_tum_estimate(test_data: Path) -> None:
    path = test_data / "tum_freiburg1_xyz" / "freiburg1_xyz-rgbdslam.txt"
    traj = read_tum(path)
    assert len(traj) == count_data_lines(path) == 788
    assert traj.stamps_s is not None
    assert traj.stamps_s[0] == 1305031102.160407


def test_real_kitti(shared_data: Path) -> None:
    path = shared_data / "evo" / "KITTI_00_gt.txt"
    assert count_data_lines(path) == 4541
    traj = read_trajectory(path)
    assert detect_format(path) == "kitti"
    assert len(traj) == 4541
    assert traj.stamps_s is None
    np.testing.assert_array_equal(
        traj.positions_xyz[1], [-4.690294e-02, -2.839928e-02, 8.586941e-01]
    )
    raw = np.loadtxt(path)[:, [0, 1, 2, 4, 5, 6, 8, 9, 10]].reshape(-1, 3, 3)
    np.testing.assert_allclose(traj.rotations, raw, rtol=0, atol=1e-6)
