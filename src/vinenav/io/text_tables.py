"""Numeric text tables: the strict reader behind the trajectory formats of
:mod:`vinenav.io.trajectories`.

A :class:`Layout` says which columns a format holds and how its fields are separated (runs of
whitespace and/or commas, or single commas for CSV); blank lines and lines whose first non-blank
character is ``#`` are skipped. :func:`load_table` parses the whole text with numpy in one call.
Only if that fails does a line-by-line scan take over, which either returns the same numbers or
raises an :class:`~vinenav.errors.InputError` naming the file, the 1-based line and the column of
the first bad field. Values are then checked on the arrays (finite in :func:`load_table`,
:func:`check_quaternions`, :func:`check_increasing`) and a failure is mapped back to its line
through the :class:`Table`.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TextIO

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError, NonUnitQuaternionWarning, RepeatedStampsWarning

Array = NDArray[np.float64]

_SEPARATORS = re.compile(r"[\s,]+")
# Quaternions shorter than this cannot be normalised (the bound of geometry.check_quats_xyzw).
_MIN_QUAT_NORM = 1e-12


@dataclass(frozen=True)
class Layout:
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


class Table:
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
        layout: Layout,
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


def _loadtxt(source: TextIO | list[str], layout: Layout) -> Array | None:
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


def _parse_fast(path: Path, layout: Layout, text: str) -> Array | None:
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
    fields: list[str], layout: Layout, path: Path, number: int, parse: Callable[[str], float]
) -> list[float]:
    """The numbers of one data line, or an :class:`InputError` for its first bad field."""
    columns = layout.columns
    width = len(columns)
    if len(fields) < width or (len(fields) > width and not layout.csv):
        expected = f"at least {width}" if layout.csv else str(width)
        noun = "field" if width == 1 else "fields"
        separated, names = (
            ("comma-separated ", ",".join(columns)) if layout.csv else ("", " ".join(columns))
        )
        raise InputError(
            f"expected {expected} {separated}{noun} ({names}), "
            f"got {len(fields)}{_blank_hint(fields, layout)}",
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


def _blank_hint(fields: list[str], layout: Layout) -> str:
    """For a CSV layout whose line holds blank-separated numbers: a word on what it looks like."""
    if layout.csv and len(fields) == 1 and len(fields[0].split()) > 1:
        return f" ({len(fields[0].split())} blank-separated values: a TUM or KITTI file?)"
    return ""


def check_unit_quaternions(table: Table, quats_xyzw: Array, tolerance: float = 1e-3) -> None:
    """Warn once (a :class:`~vinenav.errors.NonUnitQuaternionWarning`) when some quaternion's norm
    differs from 1 by more than ``tolerance``: how many lines, the worst norm and its line. Such
    quaternions are normalised on reading, which changes the rotation the file meant only if
    its writer meant something else than a rotation."""
    norms = np.linalg.norm(quats_xyzw, axis=1)
    off = np.flatnonzero(np.abs(norms - 1.0) > tolerance)
    if off.size:
        worst = int(off[np.argmax(np.abs(norms[off] - 1.0))])
        warnings.warn(
            NonUnitQuaternionWarning(
                f"{table.path}: {off.size} line(s) hold a quaternion whose norm is off 1 by more "
                f"than {tolerance:g}, the worst {norms[worst]:.6g} at line {table.line(worst)}; "
                "each is normalised to unit length"
            ),
            stacklevel=3,
        )


def _is_number(token: str, parse: Callable[[str], float]) -> bool:
    """Whether ``parse`` accepts ``token``."""
    try:
        parse(token)
    except ValueError:
        return False
    return True


def _parse_lines(path: Path, layout: Layout, text: str) -> Table:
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
    return Table(path, layout, text, values, numbers)


def load_table(path: Path, layout: Layout) -> Table:
    """The numbers of a text file in ``layout``; at least one row, all of them finite."""
    text = _read_text(path, layout.label)
    values = _parse_fast(path, layout, text)
    table = (
        _parse_lines(path, layout, text) if values is None else Table(path, layout, text, values)
    )
    if table.values.shape[0] == 0:
        raise InputError(f"no poses: the file holds no {layout.label} data lines", path=path)
    _check_finite(table)
    return table


def _check_finite(table: Table) -> None:
    """Raise at the first NaN or inf of the table (in file order)."""
    bad = np.flatnonzero(~np.isfinite(table.values))
    if bad.size:
        row, column = divmod(int(bad[0]), table.values.shape[1])
        token = table.token(row, column)
        raise table.error(row, column, f"expected a finite number, got {token!r}")


def check_quaternions(table: Table, columns_xyzw: list[int]) -> Array:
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


def check_increasing(table: Table, stamps_s: Array, column: int) -> None:
    """Raise at the first stamp (seconds) earlier than its predecessor; warn once about repeats.

    Real benchmark files repeat stamps (4-decimal stamps at 100 Hz collide); evo reads them, so
    a repeat is a :class:`~vinenav.errors.RepeatedStampsWarning` naming how many and the first
    line, not an error.
    """
    steps = np.diff(stamps_s)
    bad = np.flatnonzero(steps < 0.0)
    if bad.size:
        row = int(bad[0]) + 1
        previous = f"{table.token(row - 1, column)!r} at line {table.line(row - 1)}"
        token = table.token(row, column)
        raise table.error(
            row,
            column,
            f"stamp {token!r} is earlier than {previous}; expected stamps in time order",
        )
    repeats = np.flatnonzero(steps == 0.0)
    if repeats.size:
        row = int(repeats[0]) + 1
        warnings.warn(
            RepeatedStampsWarning(
                f"{table.path}: {repeats.size} repeated stamp(s), the first "
                f"{table.token(row, column)!r} at line {table.line(row)}; each pose is kept and "
                "paired by nearest stamp as evo does"
            ),
            stacklevel=3,
        )
