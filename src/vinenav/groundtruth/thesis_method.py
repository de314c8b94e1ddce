"""The thesis' ground-truth method, as published (SPEC.md §6; thesis §5.1, eqs. 5.1–5.3).

One landmark vector ``a`` at scan t and ``b`` at scan t+1 (the landmark's nearest beam, polar →
Cartesian), and the motion model ``A = Rot(z, θ)·Tra(y, |c|)`` written out in eq. 5.3 as::

    [b_x]   [cos θ  −sin θ  0  0 ] [a_x]        b_x = cos θ · a_x − sin θ · a_y
    [b_y] = [sin θ   cos θ  0  |c|] [a_y]   ⇒   b_y = sin θ · a_x + cos θ · a_y + c
    [b_z]   [0       0      1  0 ] [a_z]
    [ 1 ]   [0       0      0  1 ] [ 1 ]

— two equations in θ and c. With ``a = r (cos φ, sin φ)`` the first is ``r cos(θ + φ) = b_x``,
so ``θ = −φ ± arccos(b_x / r)`` and then ``c = b_y − sin θ a_x − cos θ a_y``. Integrating the
steps gives the platform's position at every scan. :data:`THESIS_ASSUMPTIONS` states what the
thesis leaves open and how vinenav settles it; they are printed with every result.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.groundtruth.reflectors import ScanReflectors

Array = NDArray[np.float64]

THESIS_ASSUMPTIONS: tuple[str, ...] = (
    "one landmark per step: the reflector with the smallest range at scan t, matched at the "
    "next scan to the reflector nearest to it in the scanner frame",
    "one beam per landmark: the beam with the smallest range (not the cylinder's centre)",
    "motion between scans = rotation θ about z and translation c along the thesis' y axis only "
    "(eqs. 5.1-5.3): no sideways motion; the thesis' y axis is the scanner's forward axis (x in "
    "REP-103) and its x axis the scanner's right (-y)",
    "b = A·a maps the landmark's coordinates at t to those at t+1, so the platform's own motion "
    "is A⁻¹; c is solved with its sign (|c| in the thesis), negative when driving forwards",
    "of the two roots of eq. 5.3 the one nearest the previous step's θ is kept; when the "
    "landmark's equations have no real root (|b_x| > |a|, e.g. noise on a landmark abeam) the "
    "next nearest is tried; a scan where none works is a gap, bridged by the next scan",
    "positions are integrated from the start pose (dead reckoning: errors accumulate); the "
    "scanner's planar motion is carried to base_link through the mount; z, roll, pitch are 0",
)


@dataclass(frozen=True)
class ThesisOptions:
    """Limits of the thesis method (SI units).

    Attributes:
        match_gate_m: largest displacement of the tracked landmark between two scans in the
            scanner frame, metres (grows by ``max_speed_m_s`` per second across gaps).
        max_speed_m_s: speed bound that widens the gate across gaps, m/s.
        max_gap_s: a landmark not matched for this long breaks the chain; later scans get no
            position (the method has no way to re-anchor).
    """

    match_gate_m: float = 0.3
    max_speed_m_s: float = 1.5
    max_gap_s: float = 1.0


@dataclass(frozen=True, eq=False)
class ThesisPoses:
    """The integrated thesis trajectory (N scans).

    Attributes:
        stamps_s: (N,) scan stamps, seconds.
        poses: (N, 3) ``x, y, ψ`` of ``base_link`` in the start pose's frame (NaN: no position).
        thetas_rad: (N,) θ of the step ending at each scan (NaN where none).
        cs_m: (N,) c of that step, metres (NaN where none).
        no_root: scans without a step because no matched landmark's equations had a real root.
        no_match: scans without a step because no landmark was found again.
        broken_at_s: stamp of the last position when the chain broke, else ``None``.
        assumptions: :data:`THESIS_ASSUMPTIONS`.
    """

    stamps_s: Array
    poses: Array
    thetas_rad: Array
    cs_m: Array
    no_root: int
    no_match: int
    broken_at_s: float | None
    assumptions: tuple[str, ...] = THESIS_ASSUMPTIONS


def thesis_from_sensor(xy: Array) -> Array:
    """Scanner-frame points (…, 2) (x forward, y left) in the thesis' axes (x right, y forward)."""
    return np.stack((-xy[..., 1], xy[..., 0]), axis=-1)


def solve_step(a_xy: Array, b_xy: Array, theta_hint_rad: float = 0.0) -> tuple[float, float] | None:
    """θ (rad) and c (m) with ``b = Rot(z, θ) a + (0, c)`` (eq. 5.3), in the thesis' axes.

    Args:
        a_xy: (2,) the landmark at scan t, metres.
        b_xy: (2,) the same landmark at scan t+1, metres.
        theta_hint_rad: of the two roots, the one nearest this angle is returned.

    Returns:
        ``(θ, c)``, or ``None`` when ``|b_x| > |a|`` (no real root).
    """
    ax, ay = float(a_xy[0]), float(a_xy[1])
    bx, by = float(b_xy[0]), float(b_xy[1])
    r = math.hypot(ax, ay)
    if r == 0.0 or abs(bx) > r:
        return None
    phi = math.atan2(ay, ax)
    spread = math.acos(bx / r)
    roots = [_wrap(-phi + spread), _wrap(-phi - spread)]
    theta = min(roots, key=lambda root: abs(_wrap(root - theta_hint_rad)))
    c = by - math.sin(theta) * ax - math.cos(theta) * ay
    return theta, c


def thesis_trajectory(
    scans: Sequence[ScanReflectors],
    mount: Array,
    start_pose: Array | None = None,
    options: ThesisOptions | None = None,
    start_index: int = 0,
) -> ThesisPoses:
    """Integrate the thesis' steps over the scans.

    Args:
        scans: reflectors per scan (the nearest beam of each is used), in time order.
        mount: (3,) planar pose ``x, y, ψ`` of the scanner in ``base_link`` (m, m, rad).
        start_pose: (3,) pose of ``base_link`` at the first scan used (default: the origin of a
            local frame).
        options: gates.
        start_index: integration starts at the first scan with a reflector from this index on.
    """
    opts = options or ThesisOptions()
    n = len(scans)
    poses = np.full((n, 3), np.nan)
    thetas = np.full(n, np.nan)
    cs = np.full(n, np.nan)
    t_base_laser = _matrix(mount)
    t_laser_base = np.linalg.inv(t_base_laser)
    t_world_laser: Array | None = None
    ref: ScanReflectors | None = None
    theta_hint = 0.0
    no_root = no_match = 0
    broken_at: float | None = None
    for index, scan in enumerate(scans):
        if ref is None:
            if index < start_index or len(scan) == 0:
                continue
            start = _matrix(np.zeros(3) if start_pose is None else start_pose)
            t_world_laser = start @ t_base_laser
            ref = scan
            poses[index] = _planar(t_world_laser @ t_laser_base)
            continue
        elapsed = scan.stamp_s - ref.stamp_s
        if elapsed > opts.max_gap_s:
            broken_at = ref.stamp_s
            break
        step, rootless = _step(
            ref, scan, opts.match_gate_m + elapsed * opts.max_speed_m_s, theta_hint
        )
        if step is None:
            no_root += rootless
            no_match += not rootless
            continue
        theta, c = step
        theta_hint = theta
        motion = np.linalg.inv(_matrix(np.array([c, 0.0, theta])))
        t_world_laser = t_world_laser @ motion  # type: ignore[operator]
        poses[index] = _planar(t_world_laser @ t_laser_base)
        thetas[index], cs[index] = theta, c
        ref = scan
    stamps = np.array([scan.stamp_s for scan in scans], dtype=np.float64)
    return ThesisPoses(stamps, poses, thetas, cs, no_root, no_match, broken_at)


def _step(
    ref: ScanReflectors, scan: ScanReflectors, gate_m: float, theta_hint: float
) -> tuple[tuple[float, float] | None, bool]:
    """The step from ``ref`` to ``scan`` on the nearest landmark of ``ref`` found in ``scan``
    whose eq. 5.3 has a real root, and whether a matched landmark had none."""
    no_root = False
    if len(scan) == 0:
        return None, no_root
    for k in np.argsort(ref.nearest_ranges_m):
        dist = np.linalg.norm(scan.nearest_xy - ref.nearest_xy[k], axis=1)
        j = int(np.argmin(dist))
        if dist[j] > gate_m:
            continue
        a = thesis_from_sensor(ref.nearest_xy[k])
        b = thesis_from_sensor(scan.nearest_xy[j])
        solved = solve_step(a, b, theta_hint)
        if solved is not None:
            return solved, no_root
        no_root = True
    return None, no_root


def _matrix(pose: Array) -> Array:
    """3×3 homogeneous planar transform of ``x, y, ψ``."""
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    return np.array([[c, -s, float(pose[0])], [s, c, float(pose[1])], [0.0, 0.0, 1.0]])


def _planar(matrix: Array) -> Array:
    return np.array([matrix[0, 2], matrix[1, 2], math.atan2(matrix[1, 0], matrix[0, 0])])


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
