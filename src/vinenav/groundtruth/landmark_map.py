"""Landmark maps: surveyed (``landmarks.csv``, read by :mod:`vinenav.io.landmarks`) or mapped on
the fly from scans.

A map holds the centres of the cylindrical reflectors in the fixed frame (``map``, ENU for the
simulator's ``RUN/landmarks.csv``), metres, and their radii. A map built on the fly is expressed
in the frame of ``base_link`` at the first scan that sees two reflectors; each new landmark's
position is the weighted mean of its first observations placed with the poses solved so far.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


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

    @classmethod
    def surveyed(
        cls, ids: tuple[str, ...], positions_xy: Array, radii_m: Array, frame_id: str = "map"
    ) -> LandmarkMap:
        """A surveyed map: exact centres (zero covariance)."""
        covs = np.zeros((len(ids), 2, 2))
        return cls(
            ids, np.asarray(positions_xy, dtype=np.float64), np.asarray(radii_m), covs, frame_id
        )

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
