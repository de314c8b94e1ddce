"""Trajectory files: TUM, KITTI and EuRoC ground truth; ROS bags through :mod:`vinenav.io.rosbag`.

Every reader returns a :class:`~vinenav.types.Trajectory` of poses ``T_frame_body`` (positions in
metres, unit quaternions xyzw, stamps in float64 seconds) exactly as the file states them; no frame
conversion is applied.

* TUM: ``timestamp tx ty tz qx qy qz qw`` per line (stamp in seconds).
* KITTI: 12 numbers per line, the row-major 3x4 matrix ``[R|t]``; no stamps unless a times file
  (one stamp in seconds per line) is given.
* EuRoC ground truth CSV: ``timestamp`` in integer nanoseconds, ``p_RS_R_x/y/z`` in metres,
  ``q_RS_w/x/y/z``; further columns (velocities, biases) are ignored.

In TUM, KITTI and times files fields are separated by any run of whitespace and/or commas; in EuRoC
files by single commas. Blank lines and lines whose first non-blank character is ``#`` are skipped.

The numbers are read by :mod:`vinenav.io.text_tables` (numpy in one call, a line-by-line scan
that names file, line and field only when that fails) and checked there: finite, non-zero
quaternions, stamps in time order (a repeated stamp is a warning). Writers replace their target
atomically and print shortest round-trip floats.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vinenav import geometry
from vinenav.errors import InputError
from vinenav.io.text_tables import (
    Layout,
    Table,
    check_increasing,
    check_quaternions,
    check_unit_quaternions,
    load_table,
)
from vinenav.output_files import write_text
from vinenav.types import Trajectory

Array = NDArray[np.float64]
PathLike = str | os.PathLike[str]

FORMATS = ("tum", "kitti", "euroc", "bag")
"""The format names :func:`detect_format` returns and :func:`read_trajectory` accepts."""

BAG_SUFFIXES = (".bag", ".mcap", ".db3")
"""File suffixes read as ROS bags (ROS 1 bag, ROS 2 mcap or sqlite3 storage file)."""

_TUM_HEADER = "# timestamp tx ty tz qx qy qz qw\n"


_TUM = Layout("TUM", ("timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"))
_KITTI = Layout(
    "KITTI", ("r11", "r12", "r13", "tx", "r21", "r22", "r23", "ty", "r31", "r32", "r33", "tz")
)
_EUROC = Layout(
    "EuRoC",
    ("timestamp", "p_RS_R_x", "p_RS_R_y", "p_RS_R_z", "q_RS_w", "q_RS_x", "q_RS_y", "q_RS_z"),
    csv=True,
)
_TIMES = Layout("KITTI times", ("timestamp",))

_KITTI_ROTATION = [0, 1, 2, 4, 5, 6, 8, 9, 10]
_KITTI_POSITION = [3, 7, 11]


def _trajectory(
    path: Path, name: str | None, stamps_s: Array | None, positions: Array, quats: Array
) -> Trajectory:
    """The trajectory read from ``path``, named by its stem unless ``name`` is given."""
    label = path.stem if name is None else name
    return Trajectory(stamps_s, np.ascontiguousarray(positions), quats, name=label)


def read_tum(path: PathLike, name: str | None = None) -> Trajectory:
    """Read a TUM trajectory: ``timestamp tx ty tz qx qy qz qw`` per line.

    Args:
        path: the file; stamps in seconds, positions in metres, quaternions xyzw (normalised on
            reading; a :class:`~vinenav.errors.NonUnitQuaternionWarning` when a norm is off 1
            by more than 1e-3).
        name: the trajectory's label; default the file's stem.

    Raises:
        InputError: missing or unreadable file, no data lines, a line without exactly 8 numeric
            fields, NaN/inf, a zero quaternion, or stamps that do not strictly increase; the
            message names the file, the line and the column.
    """
    path = Path(path)
    table = load_table(path, _TUM)
    quats = check_quaternions(table, [4, 5, 6, 7])
    check_unit_quaternions(table, quats)
    stamps = table.values[:, 0]
    check_increasing(table, stamps, 0)
    return _trajectory(path, name, stamps, table.values[:, 1:4], quats)


def _read_times(path: Path, count: int, poses_path: Path) -> Array:
    """The ``count`` stamps (seconds) of a KITTI times file belonging to ``poses_path``."""
    table = load_table(path, _TIMES)
    stamps = table.values[:, 0]
    if stamps.size != count:
        raise InputError(
            f"expected {count} stamps, one per pose of {poses_path.name}, got {stamps.size}",
            path=path,
            line=table.line(count) if stamps.size > count else None,
            field="timestamp",
        )
    check_increasing(table, stamps, 0)
    return stamps


def _check_rotations(table: Table) -> Array:
    """The (N, 3, 3) rotation blocks; raise at the first one with a non-positive determinant."""
    rotations = table.values[:, _KITTI_ROTATION].reshape(-1, 3, 3)
    determinants = np.linalg.det(rotations)
    bad = np.flatnonzero(determinants <= 0.0)
    if bad.size:
        row = int(bad[0])
        raise table.error(
            row,
            0,
            f"rotation block (r11..r33) has determinant {determinants[row]:.6g}; "
            "expected a rotation matrix (determinant 1)",
        )
    return rotations


def read_kitti(
    path: PathLike, times_path: PathLike | None = None, name: str | None = None
) -> Trajectory:
    """Read a KITTI pose file: per line the row-major 3x4 matrix ``[R|t]`` of ``T_frame_body``.

    Rotation blocks are orthonormalised on conversion to quaternions (KITTI files round them).

    Args:
        path: the pose file; translations in metres.
        times_path: optional times file, one stamp in seconds per line and pose; without it the
            trajectory's ``stamps_s`` is ``None``.
        name: the trajectory's label; default the pose file's stem.

    Raises:
        InputError: missing or unreadable file, no data lines, a line without exactly 12 numeric
            fields, NaN/inf, a rotation block with non-positive determinant; in the times file a
            bad line, a stamp count different from the pose count, or stamps that do not strictly
            increase. The message names the file, the line and the column.
    """
    path = Path(path)
    table = load_table(path, _KITTI)
    rotations = _check_rotations(table)
    stamps = None if times_path is None else _read_times(Path(times_path), len(rotations), path)
    quats = geometry.quats_xyzw_from_matrices(rotations)
    return _trajectory(path, name, stamps, table.values[:, _KITTI_POSITION], quats)


def _check_integral(table: Table, column: int) -> None:
    """Raise at the first value of ``column`` that is not a whole number (stamps in ns)."""
    values = table.values[:, column]
    bad = np.flatnonzero(values != np.trunc(values))
    if bad.size:
        row = int(bad[0])
        token = table.token(row, column)
        raise table.error(row, column, f"expected integer nanoseconds, got {token!r}")


def read_euroc(path: PathLike, name: str | None = None) -> Trajectory:
    """Read EuRoC ground truth (``state_groundtruth_estimate0/data.csv``) as ``T_R_S``.

    Stamps are integer nanoseconds in the file and become float64 seconds ``ns / 1e9``. They are
    parsed as float64, which for an integer token is the same number as ``int(token)``, so the
    seconds equal Python's ``int(token) / 1e9`` bit for bit; a stamp with a fraction (such as a
    file in seconds) is an error. Quaternions are reordered from wxyz to xyzw. Columns after
    ``q_RS_z`` are ignored.

    Args:
        path: the CSV file; header lines start with ``#``.
        name: the trajectory's label; default the file's stem.

    Raises:
        InputError: missing or unreadable file, no data lines, a line with fewer than 8 fields or
            a non-numeric one, a non-integer stamp, NaN/inf, a zero quaternion, or stamps that do
            not strictly increase; the message names the file, the line and the column.
    """
    path = Path(path)
    table = load_table(path, _EUROC)
    _check_integral(table, 0)
    quats = check_quaternions(table, [5, 6, 7, 4])
    check_unit_quaternions(table, quats)
    stamps = table.values[:, 0] / 1e9
    check_increasing(table, stamps, 0)
    return _trajectory(path, name, stamps, table.values[:, 1:4], quats)


def _format_rows(table: Array) -> str:
    """Rows of numbers as text lines, each float in its shortest round-trip form."""
    return "".join(" ".join(map(repr, row)) + "\n" for row in table.tolist())


def _require_poses(traj: Trajectory, path: Path) -> None:
    """Raise if ``traj`` has no poses (its file could not be read back)."""
    if len(traj) == 0:
        raise InputError(f"trajectory '{traj.name}' has no poses to write", path=path)


def write_tum(traj: Trajectory, path: PathLike, *, replace: bool = True) -> None:
    """Write ``traj`` as a TUM file (a ``#`` header line, then ``timestamp tx ty tz qx qy qz qw``).

    Numbers are space-separated shortest round-trip floats: reading the file back gives the same
    float64 stamps and positions (quaternions are renormalised on reading, which may move them by
    an ulp). The target is written atomically; without ``replace`` a file already there is kept.

    Args:
        traj: the trajectory; it must have stamps (seconds) and at least one pose.
        path: the output file.

    Raises:
        InputError: ``traj`` has no stamps or no poses, or the file cannot be written.
    """
    path = Path(path)
    if traj.stamps_s is None:
        raise InputError(
            f"trajectory '{traj.name}' has no stamps, which TUM requires (write KITTI instead)",
            path=path,
        )
    _require_poses(traj, path)
    table = np.column_stack((traj.stamps_s, traj.positions_xyz, traj.quats_xyzw))
    write_text(path, _TUM_HEADER + _format_rows(table), replace=replace)


def write_kitti(traj: Trajectory, path: PathLike, *, replace: bool = True) -> None:
    """Write ``traj`` as a KITTI pose file: per line the row-major 3x4 ``[R|t]``, no header.

    Stamps are not written (KITTI pose files have none). Numbers are space-separated shortest
    round-trip floats; the target is written as by :func:`write_tum`.

    Args:
        traj: the trajectory, at least one pose.
        path: the output file.

    Raises:
        InputError: ``traj`` has no poses, or the file cannot be written.
    """
    path = Path(path)
    _require_poses(traj, path)
    write_text(path, _format_rows(traj.poses[:, :3, :].reshape(-1, 12)), replace=replace)


def _first_data_line(path: Path) -> tuple[int, list[str]] | None:
    """The 1-based number and fields (TUM/KITTI separators) of the first data line, if any."""
    try:
        with path.open(encoding="utf-8-sig", errors="replace") as lines:
            for number, line in enumerate(lines, start=1):
                fields = _TUM.fields(line)
                if fields is not None:
                    return number, fields
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", path=path) from exc
    return None


def detect_format(path: PathLike) -> str:
    """The format of a trajectory file or bag: ``"tum"``, ``"kitti"``, ``"euroc"`` or ``"bag"``.

    A directory holding ``metadata.yaml`` (ROS 2 bag) or a file ending in ``.bag``, ``.mcap`` or
    ``.db3`` is a bag, a ``.csv`` file is EuRoC; otherwise the first data line decides: 8 fields
    TUM, 12 KITTI. Only the count is sniffed; the reader checks the values.

    Raises:
        InputError: missing path, a directory that is no ROS 2 bag, no data lines, or a first data
            line with neither 8 nor 12 fields.
    """
    path = Path(path)
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "bag"
        raise InputError(
            "is a directory without metadata.yaml; expected a trajectory file or a ROS 2 bag",
            path=path,
        )
    if path.suffix.lower() in BAG_SUFFIXES:
        return "bag"
    if path.suffix.lower() == ".csv":
        return "euroc"
    if not path.exists():
        raise InputError("no such file; expected a trajectory file or bag", path=path)
    first = _first_data_line(path)
    if first is None:
        raise InputError("no poses: the file holds no data lines", path=path)
    number, fields = first
    if len(fields) == len(_TUM.columns):
        return "tum"
    if len(fields) == len(_KITTI.columns):
        return "kitti"
    raise InputError(
        f"cannot tell the format: expected 8 fields ({' '.join(_TUM.columns)}) for TUM or "
        f"12 ({' '.join(_KITTI.columns)}) for KITTI, got {len(fields)}",
        path=path,
        line=number,
    )


def read_trajectory(
    path: PathLike,
    fmt: str | None = None,
    *,
    topic: str | None = None,
    times_path: PathLike | None = None,
    name: str | None = None,
) -> Trajectory:
    """Read a trajectory in any supported format.

    Args:
        path: a TUM, KITTI or EuRoC file, a ROS 1 bag or a ROS 2 bag directory.
        fmt: one of :data:`FORMATS`; ``None`` detects it with :func:`detect_format`.
        topic: the pose topic, required for bags and ignored for other formats (so one topic can
            be passed for a mix of files).
        times_path: a KITTI times file; only valid with KITTI.
        name: the trajectory's label; default the file's stem (for bags the topic's name).

    Raises:
        InputError: unknown format, a bag without ``topic``, ``times_path`` for a non-KITTI file,
            or any error of the format's reader.
    """
    path = Path(path)
    fmt = detect_format(path) if fmt is None else fmt
    if fmt not in FORMATS:
        raise InputError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}", path=path)
    if times_path is not None and fmt != "kitti":
        raise InputError(f"a times file only applies to KITTI, but this is {fmt}", path=path)
    if fmt == "tum":
        return read_tum(path, name)
    if fmt == "kitti":
        return read_kitti(path, times_path, name)
    if fmt == "euroc":
        return read_euroc(path, name)
    # rosbags is imported only for bags: it costs text-file users a fifth of a second at start-up.
    from vinenav.io.rosbag.poses import read_pose_topic

    if topic is None:
        raise InputError(_missing_topic_message(path), path=path)
    return read_pose_topic(path, topic, name)


def _missing_topic_message(path: Path) -> str:
    """Why a bag cannot be read without a topic, listing its pose topics."""
    from vinenav.io.rosbag.poses import POSE_MSGTYPES
    from vinenav.io.rosbag.read import list_topics

    poses = [t for t, kind in list_topics(path).items() if kind in POSE_MSGTYPES]
    found = ", ".join(poses) if poses else "none"
    return f"reading a bag needs a pose topic; pose topics in this bag: {found}"
