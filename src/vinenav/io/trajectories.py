"""Trajectory files: TUM, KITTI and EuRoC ground truth; ROS bags through :mod:`vinenav.io.bags`.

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

Reading parses the whole text with numpy in one call. Only if that fails does a line-by-line scan
take over, which either returns the same numbers or raises an :class:`~vinenav.errors.InputError`
naming the file, the 1-based line and the column of the first bad field. Values are then checked
on the arrays (finite, non-zero quaternions, strictly increasing stamps) and a failure is mapped
back to its line. Writers replace their target atomically and print shortest round-trip floats.
"""

from __future__ import annotations

import os
import re
import uuid
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TextIO

import numpy as np
from numpy.typing import NDArray

from vinenav import geometry
from vinenav.errors import InputError
from vinenav.types import Trajectory

Array = NDArray[np.float64]
PathLike = str | os.PathLike[str]

FORMATS = ("tum", "kitti", "euroc", "bag")
"""The format names :func:`detect_format` returns and :func:`read_trajectory` accepts."""

BAG_SUFFIXES = (".bag", ".mcap", ".db3")
"""File suffixes read as ROS bags (ROS 1 bag, ROS 2 mcap or sqlite3 storage file)."""

_SEPARATORS = re.compile(r"[\s,]+")
# Quaternions shorter than this cannot be normalised (the bound of geometry.check_quats_xyzw).
_MIN_QUAT_NORM = 1e-12
_TUM_HEADER = "# timestamp tx ty tz qx qy qz qw\n"


@dataclass(frozen=True)
class _Layout:
    """How the numbers of one text format are laid out.

    Attributes:
        label: the format's name in messages.
        columns: names of the columns that are read, in file order.
        csv: ``True`` for comma-delimited lines holding at least ``len(columns)`` fields (the rest
            is ignored); ``False`` for exactly ``len(columns)`` fields separated by runs of
            whitespace and/or commas.
    """

    label: str
    columns: tuple[str, ...]
    csv: bool = False

    def fields(self, line: str) -> list[str] | None:
        """The fields of one line, or ``None`` for a blank or comment line."""
        if self.csv:
            stripped = line.strip()
            if not stripped or stripped.startswith("#"):
                return None
            return [field.strip() for field in stripped.split(",")]
        if "," in line:
            tokens = [token for token in _SEPARATORS.split(line) if token]
        else:
            tokens = line.split()  # the same split as the pattern, but faster
        if not tokens or tokens[0].startswith("#"):
            return None
        return tokens


_TUM = _Layout("TUM", ("timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"))
_KITTI = _Layout(
    "KITTI", ("r11", "r12", "r13", "tx", "r21", "r22", "r23", "ty", "r31", "r32", "r33", "tz")
)
_EUROC = _Layout(
    "EuRoC",
    ("timestamp", "p_RS_R_x", "p_RS_R_y", "p_RS_R_z", "q_RS_w", "q_RS_x", "q_RS_y", "q_RS_z"),
    csv=True,
)
_TIMES = _Layout("KITTI times", ("timestamp",))

_KITTI_ROTATION = [0, 1, 2, 4, 5, 6, 8, 9, 10]
_KITTI_POSITION = [3, 7, 11]


class _Table:
    """The numbers of one text file, with the way back from a row to its line and fields.

    Attributes:
        path: the file.
        layout: its layout.
        text: its text.
        values: (N, len(layout.columns)) the numbers, one row per data line.
    """

    def __init__(
        self,
        path: Path,
        layout: _Layout,
        text: str,
        values: Array,
        line_numbers: list[int] | None = None,
    ) -> None:
        self.path = path
        self.layout = layout
        self.text = text
        self.values = values
        self._line_numbers = line_numbers

    @cached_property
    def lines(self) -> list[str]:
        """The lines of the text; line ``n`` (1-based) is ``lines[n - 1]``."""
        return self.text.split("\n")

    def line(self, row: int) -> int:
        """The 1-based line number of data row ``row``."""
        if self._line_numbers is None:
            self._line_numbers = [
                number
                for number, line in enumerate(self.lines, start=1)
                if self.layout.fields(line) is not None
            ]
        return self._line_numbers[row]

    def token(self, row: int, column: int) -> str:
        """The text of field ``column`` in data row ``row``."""
        fields = self.layout.fields(self.lines[self.line(row) - 1])
        assert fields is not None  # row maps to a data line by construction
        return fields[column]

    def error(self, row: int, column: int, message: str) -> InputError:
        """An :class:`InputError` located at field ``column`` of data row ``row``."""
        return InputError(
            message, path=self.path, line=self.line(row), field=self.layout.columns[column]
        )


def _read_text(path: Path, label: str) -> str:
    """The text of ``path`` (UTF-8, a BOM dropped, undecodable bytes replaced so they are located
    as non-numeric fields later)."""
    if not path.exists():
        raise InputError(f"no such file; expected a {label} file", path=path)
    if path.is_dir():
        raise InputError(f"is a directory; expected a {label} file", path=path)
    try:
        return path.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", path=path) from exc


def _header_end(text: str) -> int:
    """The offset just after the leading lines that are empty or start with ``#``."""
    offset = 0
    while text.startswith(("#", "\n"), offset):
        end = text.find("\n", offset)
        if end < 0:
            return len(text)
        offset = end + 1
    return offset


def _comments_only_at_line_starts(text: str) -> bool:
    """Whether every ``#`` in ``text`` opens a line, so numpy's comment rule (from ``#`` to the end
    of the line) skips exactly the lines ours does."""
    if text.find("#", _header_end(text)) < 0:
        return True
    return text.count("#") == text.startswith("#") + text.count("\n#")


def _loadtxt(source: TextIO | list[str], layout: _Layout) -> Array | None:
    """All data rows of an open file or a list of lines parsed by numpy in one call, or ``None``
    if numpy cannot parse them."""
    width = len(layout.columns)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpy warns on input without data lines
            if layout.csv:
                values = np.loadtxt(
                    source, delimiter=",", comments="#", usecols=range(width), ndmin=2
                )
            else:
                values = np.loadtxt(source, comments="#", ndmin=2)
    except (ValueError, OSError):  # ValueError includes UnicodeDecodeError
        return None
    if values.shape[0] == 0 or values.shape[1] != width:
        return None
    return values


def _parse_fast(path: Path, layout: _Layout, text: str) -> Array | None:
    """The rows of ``text`` (read from ``path``) parsed by numpy, or ``None`` if it cannot.

    Streaming the file to numpy again is faster than handing it lines, so lines are only made
    where commas separating fields must become blanks for numpy.
    """
    if not _comments_only_at_line_starts(text):
        return None
    if not layout.csv and "," in text:
        return _loadtxt(text.replace(",", " ").split("\n"), layout)
    try:
        with path.open(encoding="utf-8-sig") as file:
            return _loadtxt(file, layout)
    except OSError:
        return None


def _strict_float(token: str) -> float:
    """``float(token)``, refusing ``1_0`` and non-ASCII digits as numpy does.

    Raises:
        ValueError: ``token`` is no decimal number, ``nan`` or ``inf``.
    """
    if not token.isascii() or "_" in token:
        raise ValueError(token)
    return float(token)


def _parse_row(
    fields: list[str], layout: _Layout, path: Path, number: int, parse: Callable[[str], float]
) -> list[float]:
    """The numbers of one data line, or an :class:`InputError` for its first bad field."""
    columns = layout.columns
    width = len(columns)
    if len(fields) < width or (len(fields) > width and not layout.csv):
        expected = f"at least {width}" if layout.csv else str(width)
        noun = "field" if width == 1 else "fields"
        raise InputError(
            f"expected {expected} {noun} ({' '.join(columns)}), got {len(fields)}",
            path=path,
            line=number,
            field=columns[len(fields)] if len(fields) < width else None,
        )
    try:
        return [parse(token) for token in fields[:width]]
    except ValueError:
        bad = next(i for i, token in enumerate(fields[:width]) if not _is_number(token, parse))
    got = repr(fields[bad]) if fields[bad] else "an empty field"
    raise InputError(f"expected a number, got {got}", path=path, line=number, field=columns[bad])


def _is_number(token: str, parse: Callable[[str], float]) -> bool:
    """Whether ``parse`` accepts ``token``."""
    try:
        parse(token)
    except ValueError:
        return False
    return True


def _parse_lines(path: Path, layout: _Layout, text: str) -> _Table:
    """All data rows parsed line by line; raises at the first bad line.

    Numbers are parsed as numpy parses them; plain ``float`` does that for ASCII text without
    underscores, which saves checking every token.
    """
    parse = float if text.isascii() and "_" not in text else _strict_float
    rows: list[list[float]] = []
    numbers: list[int] = []
    for number, line in enumerate(text.split("\n"), start=1):
        fields = layout.fields(line)
        if fields is not None:
            rows.append(_parse_row(fields, layout, path, number, parse))
            numbers.append(number)
    values = np.array(rows, dtype=np.float64).reshape(len(rows), len(layout.columns))
    return _Table(path, layout, text, values, numbers)


def _load(path: Path, layout: _Layout) -> _Table:
    """The numbers of a text file in ``layout``; at least one row, all of them finite."""
    text = _read_text(path, layout.label)
    values = _parse_fast(path, layout, text)
    table = (
        _parse_lines(path, layout, text) if values is None else _Table(path, layout, text, values)
    )
    if table.values.shape[0] == 0:
        raise InputError(f"no poses: the file holds no {layout.label} data lines", path=path)
    _check_finite(table)
    return table


def _check_finite(table: _Table) -> None:
    """Raise at the first NaN or inf of the table (in file order)."""
    bad = np.flatnonzero(~np.isfinite(table.values))
    if bad.size:
        row, column = divmod(int(bad[0]), table.values.shape[1])
        token = table.token(row, column)
        raise table.error(row, column, f"expected a finite number, got {token!r}")


def _check_quaternions(table: _Table, columns_xyzw: list[int]) -> Array:
    """The (N, 4) quaternions xyzw taken from ``columns_xyzw``; raise at the first zero one."""
    quats = table.values[:, columns_xyzw]
    short = np.flatnonzero(np.einsum("ij,ij->i", quats, quats) < _MIN_QUAT_NORM**2)
    if short.size:
        names = " ".join(table.layout.columns[c] for c in sorted(columns_xyzw))
        raise table.error(
            int(short[0]),
            min(columns_xyzw),
            f"quaternion ({names}) is zero; expected a unit quaternion",
        )
    return quats


def _check_increasing(table: _Table, stamps_s: Array, column: int) -> None:
    """Raise at the first stamp (seconds) that does not follow its predecessor strictly."""
    bad = np.flatnonzero(np.diff(stamps_s) <= 0.0)
    if bad.size:
        row = int(bad[0]) + 1
        previous = f"{table.token(row - 1, column)!r} at line {table.line(row - 1)}"
        token = table.token(row, column)
        relation = "repeats" if stamps_s[row] == stamps_s[row - 1] else "is earlier than"
        raise table.error(
            row,
            column,
            f"stamp {token!r} {relation} {previous}; expected strictly increasing stamps",
        )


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
            reading).
        name: the trajectory's label; default the file's stem.

    Raises:
        InputError: missing or unreadable file, no data lines, a line without exactly 8 numeric
            fields, NaN/inf, a zero quaternion, or stamps that do not strictly increase; the
            message names the file, the line and the column.
    """
    path = Path(path)
    table = _load(path, _TUM)
    quats = _check_quaternions(table, [4, 5, 6, 7])
    stamps = table.values[:, 0]
    _check_increasing(table, stamps, 0)
    return _trajectory(path, name, stamps, table.values[:, 1:4], quats)


def _read_times(path: Path, count: int, poses_path: Path) -> Array:
    """The ``count`` stamps (seconds) of a KITTI times file belonging to ``poses_path``."""
    table = _load(path, _TIMES)
    stamps = table.values[:, 0]
    if stamps.size != count:
        raise InputError(
            f"expected {count} stamps, one per pose of {poses_path.name}, got {stamps.size}",
            path=path,
            line=table.line(count) if stamps.size > count else None,
            field="timestamp",
        )
    _check_increasing(table, stamps, 0)
    return stamps


def _check_rotations(table: _Table) -> Array:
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
    table = _load(path, _KITTI)
    rotations = _check_rotations(table)
    stamps = None if times_path is None else _read_times(Path(times_path), len(rotations), path)
    quats = geometry.quats_xyzw_from_matrices(rotations)
    return _trajectory(path, name, stamps, table.values[:, _KITTI_POSITION], quats)


def _check_integral(table: _Table, column: int) -> None:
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
    table = _load(path, _EUROC)
    _check_integral(table, 0)
    quats = _check_quaternions(table, [5, 6, 7, 4])
    stamps = table.values[:, 0] / 1e9
    _check_increasing(table, stamps, 0)
    return _trajectory(path, name, stamps, table.values[:, 1:4], quats)


def _format_rows(table: Array) -> str:
    """Rows of numbers as text lines, each float in its shortest round-trip form."""
    return "".join(" ".join(map(repr, row)) + "\n" for row in table.tolist())


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path``, then rename it over ``path``.

    On any failure the temporary file is removed and an existing ``path`` is left untouched.
    """
    temp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        with temp.open("x", encoding="utf-8", newline="\n") as out:
            out.write(text)
            out.flush()
            os.fsync(out.fileno())
        temp.replace(path)  # os.replace: atomic on POSIX and Windows
    except OSError as exc:
        temp.unlink(missing_ok=True)
        raise InputError(f"cannot write: {exc.strerror or exc}", path=path) from exc
    except BaseException:
        temp.unlink(missing_ok=True)
        raise


def _require_poses(traj: Trajectory, path: Path) -> None:
    """Raise if ``traj`` has no poses (its file could not be read back)."""
    if len(traj) == 0:
        raise InputError(f"trajectory '{traj.name}' has no poses to write", path=path)


def write_tum(traj: Trajectory, path: PathLike) -> None:
    """Write ``traj`` as a TUM file (a ``#`` header line, then ``timestamp tx ty tz qx qy qz qw``).

    Numbers are space-separated shortest round-trip floats: reading the file back gives the same
    float64 stamps and positions (quaternions are renormalised on reading, which may move them by
    an ulp). The target is replaced atomically.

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
    _write_atomic(path, _TUM_HEADER + _format_rows(table))


def write_kitti(traj: Trajectory, path: PathLike) -> None:
    """Write ``traj`` as a KITTI pose file: per line the row-major 3x4 ``[R|t]``, no header.

    Stamps are not written (KITTI pose files have none). Numbers are space-separated shortest
    round-trip floats; the target is replaced atomically.

    Args:
        traj: the trajectory, at least one pose.
        path: the output file.

    Raises:
        InputError: ``traj`` has no poses, or the file cannot be written.
    """
    path = Path(path)
    _require_poses(traj, path)
    _write_atomic(path, _format_rows(traj.poses[:, :3, :].reshape(-1, 12)))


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
    from vinenav.io import bags

    if topic is None:
        raise InputError(_missing_topic_message(path), path=path)
    return bags.read_pose_topic(path, topic, name)


def _missing_topic_message(path: Path) -> str:
    """Why a bag cannot be read without a topic, listing its pose topics."""
    from vinenav.io import bags

    poses = [t for t, kind in bags.list_topics(path).items() if kind in bags.SUPPORTED_MSGTYPES]
    found = ", ".join(poses) if poses else "none"
    return f"reading a bag needs a pose topic; pose topics in this bag: {found}"
