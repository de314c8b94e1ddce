"""Landmark maps: the CSV file (``id,x_m,y_m,radius_m``) and mapping on the fly from scans.

A map holds the centres of the cylindrical reflectors in the fixed frame (``map``, ENU for the
simulator's ``RUN/landmarks.csv``), metres, and their radii. A map built on the fly is expressed
in the frame of ``base_link`` at the first scan that sees two reflectors; each new landmark's
position is the weighted mean of its first observations placed with the poses solved so far.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.output_files import write_text

Array = NDArray[np.float64]
CSV_COLUMNS = ("id", "x_m", "y_m", "radius_m")


@dataclass(frozen=True, eq=False)
class LandmarkMap:
    """Reflector centres in a fixed frame.

    Attributes:
        ids: landmark identifiers as written in the file.
        positions_xy: (M, 2) centres in ``frame_id``, metres.
        radii_m: (M,) cylinder radii, metres.
        covs: (M, 2, 2) covariance of each centre, m² (zero for a surveyed map).
        frame_id: the fixed frame.
    """

    ids: tuple[str, ...]
    positions_xy: Array
    radii_m: Array
    covs: Array
    frame_id: str = "map"

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def typical_radius_m(self) -> float:
        """The median radius, metres (what the centre fit of unassociated beams assumes)."""
        return float(np.median(self.radii_m))

    def spacings_m(self) -> Array:
        """Sorted distances between all pairs of landmarks, metres."""
        diffs = self.positions_xy[:, None, :] - self.positions_xy[None, :, :]
        dist = np.linalg.norm(diffs, axis=-1)
        upper = np.triu_indices(len(self), k=1)
        return np.sort(dist[upper])


def read_landmark_map(path: str | os.PathLike[str], frame_id: str = "map") -> LandmarkMap:
    """Read ``id,x_m,y_m,radius_m`` (header required, one landmark per line).

    Raises:
        InputError: missing file or header, a non-numeric or non-finite field, a radius ≤ 0,
            duplicate ids, or fewer than two landmarks (naming the file, line and field).
    """
    source = Path(path)
    try:
        text = source.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read the landmark map: {exc.strerror}", path=source) from None
    rows = list(csv.reader(text.splitlines()))
    if not rows or tuple(cell.strip() for cell in rows[0]) != CSV_COLUMNS:
        raise InputError(f"the header must be '{','.join(CSV_COLUMNS)}'", path=source, line=1)
    ids: list[str] = []
    values: list[tuple[float, float, float]] = []
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        if len(row) != len(CSV_COLUMNS):
            raise InputError(
                f"expected {len(CSV_COLUMNS)} fields, got {len(row)}", path=source, line=line
            )
        ident = row[0].strip()
        if ident in ids:
            raise InputError(f"duplicate landmark id '{ident}'", path=source, line=line, field="id")
        numbers = []
        for name, cell in zip(CSV_COLUMNS[1:], row[1:], strict=True):
            try:
                number = float(cell)
            except ValueError:
                raise InputError(
                    f"'{cell.strip()}' is not a number", path=source, line=line, field=name
                ) from None
            if not math.isfinite(number):
                raise InputError("value is not finite", path=source, line=line, field=name)
            numbers.append(number)
        if numbers[2] <= 0.0:
            raise InputError("radius must be > 0", path=source, line=line, field="radius_m")
        ids.append(ident)
        values.append((numbers[0], numbers[1], numbers[2]))
    if len(ids) < 2:
        raise InputError(
            f"{len(ids)} landmark(s): a pose needs at least two landmarks", path=source
        )
    table = np.array(values)
    return LandmarkMap(
        tuple(ids), table[:, :2].copy(), table[:, 2].copy(), np.zeros((len(ids), 2, 2)), frame_id
    )


def landmark_map_text(landmarks: LandmarkMap) -> str:
    """The map as CSV text ``id,x_m,y_m,radius_m`` (shortest round-trip floats)."""
    lines = [",".join(CSV_COLUMNS)]
    for ident, (x, y), radius in zip(
        landmarks.ids, landmarks.positions_xy, landmarks.radii_m, strict=True
    ):
        lines.append(f"{ident},{float(x)!r},{float(y)!r},{float(radius)!r}")
    return "\n".join(lines) + "\n"


def write_landmark_map(landmarks: LandmarkMap, path: str | os.PathLike[str]) -> None:
    """Write the map as :func:`landmark_map_text`, atomically."""
    write_text(Path(path), landmark_map_text(landmarks))


@dataclass
class OnlineMapper:
    """A landmark map grown from observations placed with solved poses.

    A landmark is created from an observation that no existing landmark explains (farther than
    ``new_landmark_distance_m`` from all of them) and refined by the weighted mean of its first
    ``observations_to_freeze`` observations; after that it is frozen, so that later poses are not
    pulled by their own errors.

    Attributes:
        radius_m: radius given to every mapped landmark, metres.
        new_landmark_distance_m: an observation this far from every landmark starts a new one.
        observations_to_freeze: observations averaged before a landmark is frozen.
        frame_id: the frame of the map (``base_link`` at the first localized scan).
    """

    radius_m: float
    new_landmark_distance_m: float = 0.5
    observations_to_freeze: int = 10
    frame_id: str = "map"
    _info: list[Array] = field(default_factory=list)
    _info_mean: list[Array] = field(default_factory=list)
    _seen: list[int] = field(default_factory=list)

    def snapshot(self) -> LandmarkMap:
        """The current map (positions are information-weighted means; covs their inverses)."""
        n = len(self._info)
        positions = np.zeros((n, 2))
        covs = np.zeros((n, 2, 2))
        for k in range(n):
            covs[k] = np.linalg.inv(self._info[k])
            positions[k] = covs[k] @ self._info_mean[k]
        ids = tuple(f"L{k}" for k in range(n))
        return LandmarkMap(ids, positions, np.full(n, self.radius_m), covs, self.frame_id)

    def add(self, positions_xy: Array, covs: Array, matched: NDArray[np.intp]) -> None:
        """Fold observations placed in the map frame into the map.

        Args:
            positions_xy: (K, 2) observed centres in the map frame, metres.
            covs: (K, 2, 2) their covariances (observation and pose), m².
            matched: (K,) index of the landmark each observation was associated with, −1 if none.
        """
        current = self.snapshot().positions_xy
        for k in range(positions_xy.shape[0]):
            index = int(matched[k])
            if index < 0:
                if current.shape[0]:
                    gap = np.linalg.norm(current - positions_xy[k], axis=1).min()
                    if gap < self.new_landmark_distance_m:
                        continue
                self._info.append(np.zeros((2, 2)))
                self._info_mean.append(np.zeros(2))
                self._seen.append(0)
                index = len(self._info) - 1
                current = np.vstack((current, positions_xy[k]))
            if self._seen[index] >= self.observations_to_freeze:
                continue
            info = np.linalg.inv(covs[k])
            self._info[index] = self._info[index] + info
            self._info_mean[index] = self._info_mean[index] + info @ positions_xy[k]
            self._seen[index] += 1
