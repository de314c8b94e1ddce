"""Does the landmark map fit the scans? Spacings and residuals that reveal a wrong map.

Distances between reflectors seen in one scan do not depend on any frame, so they are compared
with the map's spacings: a map in millimetres or feet, in degrees of latitude, or of another
site shows up as spacings that no observation matches (and, with the scale factor, as a hint on
the units). A map in the right units but with landmarks misplaced shows up in the χ² of the fits
(normalised by their degrees of freedom: about 1 for a map that fits the noise model) and in the
landmarks the χ² gate keeps rejecting (one misplaced landmark among well placed ones). A map that
is the true one moved rigidly (another frame) fits perfectly and cannot be detected from the scans:
the poses are then in that frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.groundtruth.landmark_map import LandmarkMap
from vinenav.groundtruth.reflectors import ScanReflectors
from vinenav.groundtruth.scan_localizer import ScanPoses

Array = NDArray[np.float64]
_UNIT_HINTS = ((1000.0, "millimetres"), (100.0, "centimetres"), (1.0 / 0.3048, "feet"))
_MAX_NORMALISED_CHI2 = 5.0
_MIN_LOCALIZED_FRACTION = 0.5
_MIN_REJECTIONS = 5
_MAX_REJECTED_FRACTION = 0.2


@dataclass(frozen=True)
class MapFit:
    """How well the map explains the scans.

    Attributes:
        candidate_scans: scans with at least two reflectors (which could give a pose).
        localized_scans: scans that got a pose.
        median_normalised_chi2: median of χ²/dof over poses with dof > 0 (NaN if none).
        observed_spacing_m: median distance between two reflectors of one scan (NaN if none).
        problems: sentences describing a misfit; empty when the map fits.
    """

    candidate_scans: int
    localized_scans: int
    median_normalised_chi2: float
    observed_spacing_m: float
    problems: tuple[str, ...]


def check_map_fit(
    scans: Sequence[ScanReflectors], result: ScanPoses, landmarks: LandmarkMap
) -> MapFit:
    """Compare the scans with the map (see the module docstring)."""
    spacings = [
        float(d) for scan in scans if len(scan) >= 2 for d in _pair_distances(scan.centres_xy)
    ]
    candidates = int(sum(len(scan) >= 2 for scan in scans))
    localized = int(np.sum(result.ok))
    with_dof = result.ok & (result.dof > 0)
    normalised = result.chi2[with_dof] / result.dof[with_dof]
    median_chi2 = float(np.median(normalised)) if normalised.size else float("nan")
    observed = float(np.median(spacings)) if spacings else float("nan")
    problems: list[str] = []
    if candidates and localized < _MIN_LOCALIZED_FRACTION * candidates:
        map_spacings = landmarks.spacings_m()
        nearest = float(map_spacings[np.argmin(np.abs(map_spacings - observed))])
        text = (
            f"only {localized} of {candidates} scans with two or more reflectors were localized: "
            f"reflectors seen together are typically {observed:.3f} m apart, the nearest map "
            f"spacing is {nearest:.6g} (map spacings {_list(map_spacings)})"
        )
        hint = _unit_hint(nearest / observed) if observed > 0 else None
        problems.append(f"{text}; {hint}" if hint else f"{text}: is the map of this site?")
    for ident, dropped in result.landmark_rejections.items():
        seen = dropped + result.landmark_scans.get(ident, 0)
        if dropped >= _MIN_REJECTIONS and dropped > _MAX_REJECTED_FRACTION * seen:
            problems.append(
                f"landmark {ident} was rejected by the χ² gate in {dropped} of the {seen} scans "
                "that saw it: is it where the map puts it?"
            )
    if np.isfinite(median_chi2) and median_chi2 > _MAX_NORMALISED_CHI2:
        problems.append(
            f"median χ²/dof of the poses is {median_chi2:.1f} (about 1 expected): the landmarks "
            "are not where the map puts them, or the range noise is larger than modelled"
        )
    return MapFit(candidates, localized, median_chi2, observed, tuple(problems))


def _pair_distances(points: Array) -> Array:
    diffs = points[:, None, :] - points[None, :, :]
    dist = np.linalg.norm(diffs, axis=-1)
    return np.asarray(dist[np.triu_indices(points.shape[0], k=1)])


def _unit_hint(ratio: float) -> str | None:
    """A guess of the map's units from map spacing / observed spacing."""
    for factor, unit in _UNIT_HINTS:
        if abs(ratio / factor - 1.0) < 0.05:
            return f"the map's distances are {ratio:.4g}× the observed ones: is it in {unit}?"
    if ratio < 1e-3:
        return (
            f"the map's distances are {ratio:.3g}× the observed ones: is it in degrees of "
            "latitude/longitude instead of metres in the map frame?"
        )
    return None


def _list(values: Array, limit: int = 5) -> str:
    shown = ", ".join(f"{v:.6g}" for v in values[:limit])
    return f"{shown}, …" if values.size > limit else shown
