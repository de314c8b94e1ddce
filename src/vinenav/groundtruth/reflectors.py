"""Retro-reflective landmarks in 2-D LiDAR scans: intensity gate, beam grouping, centre fit.

A reflector observation is a run of consecutive beams of one scan whose intensity exceeds the gate
(the thesis used 1500, "intensity > 1500") and whose ranges do not jump. For each run this module
keeps both the thesis' measurement — the single beam with the smallest range — and the centre of
the cylinder of known radius R fitted to all beams of the run, in two steps:

1. silhouette: the bearing β is the middle of the beams that hit, ``(α_first + α_last)/2``. With
   beams δ apart its error is a quantisation error of known law: for ``f = frac(2w/δ)``
   (``w = asin(R/D)`` the cylinder's angular half-width) a mixture of uniform laws of variance
   ``δ²/12 · ((1−f)³ + f³)``. The distance D averages ``ρ_i cos(α_i−β) + √(R² − e_i²)``,
   ``e_i = ρ_i sin(α_i−β)`` (each hit point lies on the circle).
2. circle fit: Gauss-Newton on all hit points (``|p_i − c| = R``, each weighted by its range
   noise projected on the residual, second order included) with the silhouette's bearing as a
   prior — on the 2–4 beams that hit a 10 cm post at 3–7 m a free circle fit is ill-conditioned
   across the beam and its linearised covariance overconfident; the bearing prior fixes both.

The covariance follows the range-noise model of a SICK LMS1xx: a statistical error σ independent
per beam, and a systematic error σ_b shared by the beams of one reflector. A single beam puts the
centre ``πR/4`` behind it (the mean of ``√(R² − e²)`` for an offset ``e`` uniform in ±R) with that
offset's variance across and along the beam. Reflectors whose silhouette is cut — by the edge of
the field of view, or by a nearer object next to them — are dropped: their bearing is biased.
Everything is in the scanner frame (``LaserScan.header.frame_id``: x forward, y left), metres and
radians.

Scans are processed as one batch (all beams of all scans in flat arrays) so that the cost per scan
is a few array operations, not a Python loop over beams.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.types import LaserScanSample

Array = NDArray[np.float64]
THESIS_INTENSITY_THRESHOLD = 1500.0
"""The thesis' intensity gate (device units; found by trials on its SICK LMS111)."""
# Var[√(R²−e²)]/R² for e uniform in ±R: E[1 − e²/R²] − (π/4)² = 2/3 − π²/16.
_SINGLE_BEAM_DEPTH_VAR = 2.0 / 3.0 - np.pi**2 / 16.0
_ITERATIONS = 3


@dataclass(frozen=True)
class ReflectorOptions:
    """How reflectors are found and how noisy their ranges are.

    Attributes:
        intensity_threshold: beams with intensity strictly above it are reflective (device units).
        radius_m: radius of the cylindrical landmarks, metres (used by the centre fit).
        max_range_jump_m: consecutive reflective beams whose ranges differ by more start a new
            reflector, metres.
        range_sigma_m: statistical (per beam, independent) range error, 1σ, metres.
        range_bias_sigma_m: systematic range error shared by the beams of one reflector, 1σ,
            metres; the default is a uniform error within ±30 mm (SICK LMS111 systematic error
            bound, the simulator's ``systematic_max_m``): 0.03/√3.
    """

    intensity_threshold: float = THESIS_INTENSITY_THRESHOLD
    radius_m: float = 0.05
    max_range_jump_m: float = 0.15
    range_sigma_m: float = 0.012
    range_bias_sigma_m: float = 0.03 / 3.0**0.5


@dataclass(frozen=True, eq=False)
class ScanReflectors:
    """The reflectors seen in one scan (K of them), in the scanner frame.

    Attributes:
        stamp_s: the scan's stamp, seconds.
        frame_id: the scanner frame.
        centres_xy: (K, 2) fitted cylinder centres, metres.
        centre_covs: (K, 2, 2) covariances of the centres, m².
        nearest_xy: (K, 2) the nearest beam's end point per reflector (the thesis' measurement).
        nearest_ranges_m: (K,) range of that beam, metres.
        beam_counts: (K,) number of beams per reflector.
    """

    stamp_s: float
    frame_id: str
    centres_xy: Array
    centre_covs: Array
    nearest_xy: Array
    nearest_ranges_m: Array
    beam_counts: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.centres_xy.shape[0])


def check_intensities(scan: LaserScanSample, index: int = 0) -> None:
    """Raise :class:`InputError` unless ``scan`` carries one intensity per beam."""
    ranges = np.asarray(scan.ranges_m)
    intensities = np.asarray(scan.intensities)
    if intensities.size == 0:
        raise InputError(
            f"scan {index} (stamp {scan.stamp_s:.3f} s, frame '{scan.frame_id}') has no "
            "intensities: reflector landmarks can only be told apart by their intensity",
            field="intensities",
        )
    if intensities.shape != ranges.shape:
        raise InputError(
            f"scan {index} (stamp {scan.stamp_s:.3f} s) has {intensities.size} intensities for "
            f"{ranges.size} ranges",
            field="intensities",
        )


def with_range_offset(scans: Sequence[ScanReflectors], offset_m: float) -> list[ScanReflectors]:
    """New reflectors with a common range offset removed from the centres (each moved by
    ``−offset_m`` along its bearing); the thesis' nearest beams are left as measured."""
    out = []
    for scan in scans:
        norms = np.linalg.norm(scan.centres_xy, axis=1)
        scale = (norms - offset_m) / np.maximum(norms, 1e-12)
        out.append(
            ScanReflectors(
                scan.stamp_s,
                scan.frame_id,
                scan.centres_xy * scale[:, None],
                scan.centre_covs,
                scan.nearest_xy,
                scan.nearest_ranges_m,
                scan.beam_counts,
            )
        )
    return out


def extract_reflectors(
    scans: Sequence[LaserScanSample], options: ReflectorOptions | None = None
) -> list[ScanReflectors]:
    """Find the reflectors of every scan.

    Args:
        scans: LaserScan samples; each must carry intensities (one per beam).
        options: gate, radius and noise model; defaults to the thesis gate (1500).

    Returns:
        One :class:`ScanReflectors` per scan, in order (possibly with no reflector).

    Raises:
        InputError: a scan without intensities (field ``intensities``).
    """
    opts = options or ReflectorOptions()
    for index, scan in enumerate(scans):
        check_intensities(scan, index)
    if not scans:
        return []
    ranges, intensities, counts = _stack(scans)
    width = ranges.shape[1]
    range_min = np.array([scan.range_min_m for scan in scans])[:, None]
    range_max = np.array([scan.range_max_m for scan in scans])[:, None]
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(ranges) & (ranges >= range_min) & (ranges <= range_max)
        reflective = valid & (intensities > opts.intensity_threshold)
    beams = np.flatnonzero(reflective)
    owner = beams // width
    index_in_scan = beams % width
    angle_min = np.array([scan.angle_min_rad for scan in scans])
    increment = np.array([scan.angle_increment_rad for scan in scans])
    angles = angle_min[owner] + increment[owner] * index_in_scan
    increments = np.abs(increment[owner])
    r = ranges.ravel()[beams]
    starts = _run_starts(beams, owner, r, opts.max_range_jump_m)
    # What each beam next to a run saw: a return of any intensity, or nothing (inf).
    around = np.where(valid, ranges, np.inf).ravel()
    whole = _whole_runs(beams, starts, r, around, index_in_scan, counts[owner], opts.radius_m)
    run = np.cumsum(np.isin(np.arange(beams.size), starts)) - 1
    kept = whole[run] if beams.size else np.zeros(0, dtype=bool)
    beams, angles, increments, r, owner = (a[kept] for a in (beams, angles, increments, r, owner))
    starts = _run_starts(beams, owner, r, opts.max_range_jump_m)
    fits = _fit_runs(r, angles, increments, starts, opts)
    run_owner = owner[starts] if starts.size else np.zeros(0, dtype=np.intp)
    return _per_scan(scans, run_owner, fits)


def _stack(scans: Sequence[LaserScanSample]) -> tuple[Array, Array, NDArray[np.intp]]:
    """Ranges and intensities as (S, N) arrays (shorter scans padded with NaN / 0), and the
    beam count of each scan."""
    counts = np.array([len(scan.ranges_m) for scan in scans], dtype=np.intp)
    if np.all(counts == counts[0]):
        ranges = np.array([scan.ranges_m for scan in scans], dtype=np.float64)
        intensities = np.array([scan.intensities for scan in scans], dtype=np.float64)
        return ranges, intensities, counts
    ranges = np.full((len(scans), int(counts.max())), np.nan)
    intensities = np.zeros_like(ranges)
    for row, scan in enumerate(scans):
        ranges[row, : counts[row]] = scan.ranges_m
        intensities[row, : counts[row]] = scan.intensities
    return ranges, intensities, counts


def _run_starts(
    beams: NDArray[np.intp], owner: NDArray[np.intp], r: Array, jump: float
) -> NDArray[np.intp]:
    """Indices (into the kept beams) where a new reflector starts."""
    if beams.size == 0:
        return np.zeros(0, dtype=np.intp)
    new = np.ones(beams.size, dtype=bool)
    new[1:] = (np.diff(beams) != 1) | (np.diff(owner) != 0) | (np.abs(np.diff(r)) > jump)
    return np.flatnonzero(new)


def _whole_runs(
    beams: NDArray[np.intp],
    starts: NDArray[np.intp],
    r: Array,
    around: Array,
    index_in_scan: NDArray[np.intp],
    beam_counts: NDArray[np.intp],
    radius: float,
) -> NDArray[np.bool_]:
    """Runs whose silhouette is whole: not cut by the edge of the field of view, and not hidden
    on either side by a nearer object (a neighbouring beam shorter by more than the diameter).

    ``beams`` index the flattened (S, N) scans, ``around`` is that flat array of ranges."""
    if starts.size == 0:
        return np.zeros(0, dtype=bool)
    ends = np.append(starts[1:], beams.size) - 1
    whole = np.ones(starts.size, dtype=bool)
    for edge, step in ((starts, -1), (ends, 1)):
        neighbour = index_in_scan[edge] + step
        inside = (neighbour >= 0) & (neighbour < beam_counts[edge])
        seen = around[np.where(inside, beams[edge] + step, beams[edge])]
        whole &= inside & ~(seen < r[edge] - 2.0 * radius)
    return whole


@dataclass(frozen=True, eq=False)
class _Fits:
    centres_xy: Array
    covs: Array
    nearest_xy: Array
    nearest_r: Array
    counts: NDArray[np.int64]


def _fit_runs(
    r: Array, angles: Array, increments: Array, starts: NDArray[np.intp], opts: ReflectorOptions
) -> _Fits:
    """Centre and covariance of every run at once (see :func:`extract_reflectors`)."""
    n_runs = starts.size
    if n_runs == 0:
        empty = np.zeros((0, 2))
        return _Fits(empty, np.zeros((0, 2, 2)), empty, np.zeros(0), np.zeros(0, dtype=np.int64))
    ends = np.append(starts[1:], r.size) - 1
    run = np.repeat(np.arange(n_runs), ends - starts + 1)
    counts = (ends - starts + 1).astype(np.int64)
    radius = opts.radius_m
    # Bearing: the middle of the silhouette (the beams that hit the cylinder).
    bearing = 0.5 * (angles[starts] + angles[ends])
    off = angles - bearing[run]
    lateral = np.clip(r * np.sin(off), -radius, radius)
    # Distance: every beam's hit point is on the circle of radius R about the centre.
    per_beam = r * np.cos(off) + np.sqrt(radius**2 - lateral**2)
    distance = _sums(run, per_beam, n_runs) / counts
    single = counts == 1
    # One beam: where it hit the cylinder is unknown (offset e uniform in ±R): E[√(R²−e²)] = πR/4.
    distance = np.where(single, r[starts] + radius * np.pi / 4.0, distance)
    half_width = np.arcsin(np.minimum(radius / distance, 1.0))
    inc = increments[starts]
    phase = np.mod(2.0 * half_width / inc, 1.0)
    bearing_var = np.where(
        single, half_width**2 / 3.0, inc**2 / 12.0 * ((1.0 - phase) ** 3 + phase**3)
    )
    distance_var = opts.range_sigma_m**2 / counts + opts.range_bias_sigma_m**2
    distance_var = distance_var + np.where(single, _SINGLE_BEAM_DEPTH_VAR * radius**2, 0.0)
    along = np.column_stack((np.cos(bearing), np.sin(bearing)))
    across = np.column_stack((-along[:, 1], along[:, 0]))
    outer_along = np.einsum("ki,kj->kij", along, along)
    outer_across = np.einsum("ki,kj->kij", across, across)
    lateral_var = distance**2 * bearing_var
    centres, covs = _refine(r, angles, run, along * distance[:, None], across, lateral_var, opts)
    single_covs = (
        distance_var[:, None, None] * outer_along + lateral_var[:, None, None] * outer_across
    )
    centres = np.where(single[:, None], along * distance[:, None], centres)
    covs = np.where(single[:, None, None], single_covs, covs)
    order = np.lexsort((r, run))
    nearest = order[starts]
    points = np.column_stack((np.cos(angles[nearest]), np.sin(angles[nearest]))) * r[nearest, None]
    return _Fits(centres, covs, points, r[nearest], counts)


def _refine(
    r: Array,
    angles: Array,
    run: NDArray[np.intp],
    centres: Array,
    across: Array,
    lateral_var: Array,
    opts: ReflectorOptions,
) -> tuple[Array, Array]:
    """Gauss-Newton on ``Σ w_i (|p_i − c| − R − m_i)² + (v·c)²/s²``: every hit point on the circle
    and the silhouette's bearing (``v`` across it, ``s²`` its variance). A range error δ along
    ray ``u_i`` moves the residual by ``g δ + (1 − g²) δ²/2R`` (``g = n_i·u_i``), whose mean
    ``m_i`` and inverse variance ``w_i`` follow; the second-order term matters at grazing
    incidence. Covariance: the inverse of the information plus the shared bias, ``σ_b² h hᵀ``
    with ``h = I⁻¹ Σ w_i g_i n_i``."""
    n_runs = centres.shape[0]
    rays = np.column_stack((np.cos(angles), np.sin(angles)))
    points = rays * r[:, None]
    sigma2 = opts.range_sigma_m**2
    total2 = sigma2 + opts.range_bias_sigma_m**2  # (the bias is squared too at second order)
    prior_w = 1.0 / lateral_var
    info = np.zeros((n_runs, 2, 2))
    for _ in range(_ITERATIONS + 1):
        offsets = points - centres[run]
        dist = np.linalg.norm(offsets, axis=1)
        normals = offsets / np.maximum(dist, 1e-12)[:, None]
        gain = np.einsum("ij,ij->i", normals, rays)
        # |p + δu − c| = R + g δ + (1 − g²) δ²/2R + …: the residual's mean and variance.
        curl = (1.0 - gain**2) / (2.0 * opts.radius_m)
        w = 1.0 / (sigma2 * gain**2 + 2.0 * total2**2 * curl**2)
        residuals = dist - opts.radius_m - total2 * curl
        info = prior_w[:, None, None] * np.einsum("ki,kj->kij", across, across)
        for a in range(2):
            for b in range(a, 2):
                info[:, a, b] += _sums(run, w * normals[:, a] * normals[:, b], n_runs)
                info[:, b, a] = info[:, a, b]
        if _ == _ITERATIONS:
            break
        rhs = -prior_w[:, None] * across * np.einsum("ki,ki->k", across, centres)[:, None]
        rhs += np.column_stack(
            [_sums(run, w * normals[:, a] * residuals, n_runs) for a in range(2)]
        )
        centres = centres + np.linalg.solve(info, rhs[:, :, None])[:, :, 0]
    cov = np.linalg.inv(info)
    shared = np.column_stack([_sums(run, w * gain * normals[:, a], n_runs) for a in range(2)])
    g = np.einsum("kij,kj->ki", cov, shared)
    return centres, cov + opts.range_bias_sigma_m**2 * np.einsum("ki,kj->kij", g, g)


def _sums(run: NDArray[np.intp], weights: Array, n_runs: int) -> Array:
    """Per-run sums of ``weights``."""
    return np.bincount(run, weights, minlength=n_runs).astype(np.float64, copy=False)


def _per_scan(
    scans: Sequence[LaserScanSample], run_owner: NDArray[np.intp], fits: _Fits
) -> list[ScanReflectors]:
    """Split the batched fits back into one :class:`ScanReflectors` per scan."""
    bounds = np.searchsorted(run_owner, np.arange(len(scans) + 1))
    out = []
    for index, scan in enumerate(scans):
        lo, hi = int(bounds[index]), int(bounds[index + 1])
        out.append(
            ScanReflectors(
                stamp_s=float(scan.stamp_s),
                frame_id=scan.frame_id,
                centres_xy=fits.centres_xy[lo:hi],
                centre_covs=fits.covs[lo:hi],
                nearest_xy=fits.nearest_xy[lo:hi],
                nearest_ranges_m=fits.nearest_r[lo:hi],
                beam_counts=fits.counts[lo:hi],
            )
        )
    return out
