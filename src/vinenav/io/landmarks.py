"""The landmark map file ``landmarks.csv``: ``id,x_m,y_m,radius_m``, one reflector per line.

Centres in the map's fixed frame (``map``, ENU at the datum for the simulator), metres; radii in
metres. The simulator writes it beside a recording's data, the LiDAR reference reads it (or writes
the map it built on the fly), and the report draws it.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError

Array = NDArray[np.float64]
COLUMNS = ("id", "x_m", "y_m", "radius_m")


@dataclass(frozen=True, eq=False)
class LandmarkTable:
    """The rows of a landmark file.

    Attributes:
        ids: landmark identifiers as written.
        positions_xy: (M, 2) centres in the map frame, metres.
        radii_m: (M,) cylinder radii, metres.
    """

    ids: tuple[str, ...]
    positions_xy: Array
    radii_m: Array

    def __len__(self) -> int:
        return len(self.ids)


def read_landmarks(path: Path) -> LandmarkTable:
    """Read ``id,x_m,y_m,radius_m`` (header required; blank lines ignored).

    Raises:
        InputError: a missing file or header, a wrong field count, a non-numeric or non-finite
            field, a radius <= 0 or a duplicate id (naming the file, line and field).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read the landmark map: {exc.strerror}", path=path) from None
    rows = list(csv.reader(text.splitlines()))
    if not rows or tuple(cell.strip() for cell in rows[0]) != COLUMNS:
        raise InputError(f"the header must be '{','.join(COLUMNS)}'", path=path, line=1)
    ids: list[str] = []
    values: list[list[float]] = []
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        if len(row) != len(COLUMNS):
            raise InputError(
                f"expected {len(COLUMNS)} fields, got {len(row)}", path=path, line=line
            )
        ident = row[0].strip()
        if ident in ids:
            raise InputError(f"duplicate landmark id '{ident}'", path=path, line=line, field="id")
        numbers = [
            _number(cell, path, line, name) for name, cell in zip(COLUMNS[1:], row[1:], strict=True)
        ]
        if numbers[2] <= 0.0:
            raise InputError("radius must be > 0", path=path, line=line, field="radius_m")
        ids.append(ident)
        values.append(numbers)
    table = np.array(values, dtype=np.float64).reshape(-1, 3)
    return LandmarkTable(tuple(ids), table[:, :2].copy(), table[:, 2].copy())


def _number(cell: str, path: Path, line: int, name: str) -> float:
    try:
        number = float(cell)
    except ValueError:
        raise InputError(
            f"'{cell.strip()}' is not a number", path=path, line=line, field=name
        ) from None
    if not math.isfinite(number):
        raise InputError("value is not finite", path=path, line=line, field=name)
    return number


def landmarks_text(table: LandmarkTable) -> str:
    """The table as CSV text (shortest round-trip floats, so reading it back is exact)."""
    lines = [",".join(COLUMNS)]
    for ident, (x, y), radius in zip(table.ids, table.positions_xy, table.radii_m, strict=True):
        lines.append(f"{ident},{float(x)!r},{float(y)!r},{float(radius)!r}")
    return "\n".join(lines) + "\n"
