"""Drive plans and the path follower that stands in for the thesis' manual driving.

A plan is a planar path in the world frame (``map``, ENU), sampled every :data:`PATH_STEP_M`, and
a cruise speed. :class:`PathFollower` tracks it on the true pose with pure pursuit, perturbs the
speed with a Gauss–Markov noise (a driver never holds 0.4 m/s exactly) and brakes to a stop at
its end. :func:`plan_path` also checks the path stays on the ground and in the alleys.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vinenav.errors import InputError
from vinenav.sim.checks import ROBOT_LENGTH_M, ROBOT_WIDTH_M
from vinenav.sim.layout import field_bounds, gap_center_y
from vinenav.sim.scenario import Plan, Scenario

Array = NDArray[np.float64]
PATH_STEP_M = 0.02
STOP_DECEL_M_S2 = 0.5
END_TOLERANCE_M = 0.01


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """Path points (N, 2) in map, metres; start heading (rad); cruise speed (m/s)."""

    points_xy: Array
    start_yaw_rad: float
    speed_m_s: float

    @property
    def length_m(self) -> float:
        """Path length, metres."""
        return float(np.sum(np.linalg.norm(np.diff(self.points_xy, axis=0), axis=1)))

    def nominal_duration_s(self) -> float:
        """Time to drive the path at cruise speed plus time to stop, seconds."""
        return self.length_m / self.speed_m_s + self.speed_m_s / STOP_DECEL_M_S2 + 1.0


def _segment(a: Array, b: Array) -> Array:
    n = max(math.ceil(float(np.linalg.norm(b - a)) / PATH_STEP_M), 1)
    return np.asarray(a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a))


def _arc(center: Array, radius: float, start: float, sweep: float) -> Array:
    n = max(math.ceil(abs(sweep) * radius / PATH_STEP_M), 2)
    angles = start + np.linspace(0.0, sweep, n + 1)
    return np.asarray(center + radius * np.column_stack([np.cos(angles), np.sin(angles)]))


def plan_path(scenario: Scenario, source: str = "scenario") -> PlannedPath:
    """The path of ``scenario.plan``; raises :class:`InputError` if it leaves the field or runs
    through a row's canopy."""
    plan, vineyard = scenario.plan, scenario.vineyard
    y0 = gap_center_y(vineyard, plan.gap)
    if plan.kind == "straight":
        x0 = plan.start_x_m
        if x0 is None:
            x0 = vineyard.landmarks.first_x_m - plan.start_before_landmark_m
        points = _segment(np.array([x0, y0]), np.array([x0 + plan.distance_m, y0]))
        field_name = "plan.distance_m"
    else:
        points = _serpentine(plan, scenario, y0)
        field_name = "plan.passes"
    _check_path(points, scenario, source, field_name)
    return PlannedPath(points, 0.0, plan.speed_m_s)


def _serpentine(plan: Plan, scenario: Scenario, y0: float) -> Array:
    """Alternate alleys from ``plan.gap`` upwards, U-turning in the headlands."""
    rows = scenario.vineyard.rows
    x_start = 0.0 if plan.start_x_m is None else plan.start_x_m
    x_far, x_near = rows.length_m + plan.row_entry_m, -plan.row_entry_m
    radius = 0.5 * rows.spacing_m
    pieces = [_segment(np.array([x_start, y0]), np.array([x_far, y0]))]
    for k in range(1, plan.passes):
        y_prev, y = y0 + (k - 1) * rows.spacing_m, y0 + k * rows.spacing_m
        if k % 2 == 1:
            pieces.append(_arc(np.array([x_far, y_prev + radius]), radius, -0.5 * math.pi, math.pi))
            pieces.append(_segment(np.array([x_far, y]), np.array([x_near, y])))
        else:
            pieces.append(_arc(np.array([x_near, y_prev + radius]), radius, -0.5 * math.pi,
                               -math.pi))  # fmt: skip
            pieces.append(_segment(np.array([x_near, y]), np.array([x_far, y])))
    return np.concatenate([p[:-1] for p in pieces[:-1]] + [pieces[-1]])


def _check_path(points: Array, scenario: Scenario, source: str, field_name: str) -> None:
    rows = scenario.vineyard.rows
    x_min, y_min, x_max, y_max = field_bounds(scenario.vineyard)
    reach = 0.5 * ROBOT_LENGTH_M
    outside = (
        (points[:, 0] < x_min + reach) | (points[:, 0] > x_max - reach)
        | (points[:, 1] < y_min + reach) | (points[:, 1] > y_max - reach)
    )  # fmt: skip
    if np.any(outside):
        x, y = points[int(np.argmax(outside))]
        raise InputError(
            f"the plan leaves the field at ({x:.2f}, {y:.2f}) m; the ground spans x "
            f"[{x_min:g}, {x_max:g}], y [{y_min:g}, {y_max:g}] m",
            path=source,
            field=field_name,
        )
    in_rows = (points[:, 0] >= 0.0) & (points[:, 0] <= rows.length_m)
    clearance = 0.5 * (rows.canopy_width_m + ROBOT_WIDTH_M)
    offset = np.abs(points[:, 1] / rows.spacing_m - np.round(points[:, 1] / rows.spacing_m))
    hits = in_rows & (offset * rows.spacing_m < clearance)
    if np.any(hits):
        x, y = points[int(np.argmax(hits))]
        raise InputError(
            f"the plan drives through a vine row at ({x:.2f}, {y:.2f}) m",
            path=source,
            field=field_name,
        )


class PathFollower:
    """Pure pursuit on the true planar pose, with a noisy cruise speed and a braking stop."""

    def __init__(self, path: PlannedPath, plan: Plan, rng: np.random.Generator) -> None:
        self.path = path
        self.plan = plan
        self.rng = rng
        steps = np.linalg.norm(np.diff(path.points_xy, axis=0), axis=1)
        self.arc_m = np.concatenate(([0.0], np.cumsum(steps)))
        self.index = 0
        self.speed_noise = 0.0
        self.finished = False

    def command(self, x: float, y: float, yaw: float, dt: float) -> tuple[float, float]:
        """Body-speed command ``(v m/s, ω rad/s)`` for the pose ``(x, y, yaw)`` in map."""
        pts = self.path.points_xy
        window = pts[self.index : self.index + 60]
        self.index += int(np.argmin(np.sum((window - (x, y)) ** 2, axis=1)))
        remaining = self.arc_m[-1] - self.arc_m[self.index]
        if self.index == len(pts) - 1:
            delta = pts[-1] - pts[-2]
            remaining = float(np.dot(pts[-1] - (x, y), delta) / np.linalg.norm(delta))
        if self.finished or remaining < END_TOLERANCE_M:
            self.finished = True
            return 0.0, 0.0

        tau = self.plan.speed_noise_time_constant_s
        decay = math.exp(-dt / tau)
        kick = self.plan.speed_noise_std_m_s * math.sqrt(1.0 - decay * decay)
        self.speed_noise = decay * self.speed_noise + kick * float(self.rng.standard_normal())
        v = max(self.path.speed_m_s + self.speed_noise, 0.0)
        v = min(v, math.sqrt(2.0 * STOP_DECEL_M_S2 * remaining) + 0.02)

        target_s = self.arc_m[self.index] + self.plan.lookahead_m
        k = min(int(np.searchsorted(self.arc_m, target_s)), len(pts) - 1)
        tx, ty = pts[k]
        if k == len(pts) - 1:
            extra = target_s - self.arc_m[-1]
            direction = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
            tx, ty = pts[-1] + extra * direction
        alpha = math.atan2(ty - y, tx - x) - yaw
        alpha = math.atan2(math.sin(alpha), math.cos(alpha))
        lookahead = max(math.hypot(tx - x, ty - y), 1e-6)
        return v, v * 2.0 * math.sin(alpha) / lookahead
