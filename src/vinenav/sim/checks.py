"""Scenario checks that pydantic's per-field bounds cannot express.

Every error is an :class:`~vinenav.errors.InputError` naming the scenario's source and the dotted
field, e.g. ``scenario.yaml: field 'vineyard.rows.spacing_m': must be > 0, got -1``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vinenav.errors import InputError

if TYPE_CHECKING:
    from vinenav.sim.scenario import Scenario

ROBOT_WIDTH_M = 0.67
ROBOT_LENGTH_M = 0.99
ALLEY_MARGIN_M = 0.05


def check_scenario(scenario: Scenario, source: str = "scenario") -> None:
    """Cross-field checks pydantic's per-field bounds cannot express; raise naming the field."""
    rows, lm = scenario.vineyard.rows, scenario.vineyard.landmarks
    alley = rows.spacing_m - rows.canopy_width_m
    if alley < ROBOT_WIDTH_M + 2.0 * ALLEY_MARGIN_M:
        raise InputError(
            f"rows leave {alley:.3f} m between canopies, narrower than the "
            f"{ROBOT_WIDTH_M} m wide robot plus {ALLEY_MARGIN_M} m on each side",
            path=source,
            field="vineyard.rows.spacing_m",
        )
    if rows.vine_spacing_max_m < rows.vine_spacing_min_m:
        raise InputError(
            f"must be >= vine_spacing_min_m ({rows.vine_spacing_min_m}), "
            f"got {rows.vine_spacing_max_m}",
            path=source,
            field="vineyard.rows.vine_spacing_max_m",
        )
    if rows.canopy_top_m <= rows.canopy_bottom_m:
        raise InputError(
            f"must be > canopy_bottom_m ({rows.canopy_bottom_m}), got {rows.canopy_top_m}",
            path=source,
            field="vineyard.rows.canopy_top_m",
        )
    gaps = rows.count - 1
    for name, gap in (("vineyard.landmarks.gap", lm.gap), ("plan.gap", scenario.plan.gap)):
        if gap >= gaps:
            raise InputError(
                f"must be < {gaps} (alleys between {rows.count} rows), got {gap}",
                path=source,
                field=name,
            )
    plan = scenario.plan
    if plan.kind == "serpentine" and plan.gap + plan.passes > gaps:
        raise InputError(
            f"must be <= {gaps - plan.gap} (alleys from plan.gap {plan.gap} in {rows.count} "
            f"rows), got {plan.passes}",
            path=source,
            field="plan.passes",
        )
    for i, cover in enumerate(scenario.vineyard.canopy_cover):
        if cover.gap >= gaps:
            raise InputError(
                f"must be < {gaps}, got {cover.gap}",
                path=source,
                field=f"vineyard.canopy_cover.{i}.gap",
            )
        if cover.x_end_m <= cover.x_start_m:
            raise InputError(
                f"must be > x_start_m ({cover.x_start_m}), got {cover.x_end_m}",
                path=source,
                field=f"vineyard.canopy_cover.{i}.x_end_m",
            )
    if scenario.plan.speed_m_s > scenario.vehicle.max_speed_m_s:
        raise InputError(
            f"must be <= vehicle.max_speed_m_s ({scenario.vehicle.max_speed_m_s}), "
            f"got {scenario.plan.speed_m_s}",
            path=source,
            field="plan.speed_m_s",
        )
    gnss = scenario.sensors.gnss
    if not gnss.single_min_satellites <= gnss.float_min_satellites <= gnss.fix_min_satellites:
        raise InputError(
            "must hold single_min_satellites <= float_min_satellites <= fix_min_satellites, got "
            f"{gnss.single_min_satellites}, {gnss.float_min_satellites}, {gnss.fix_min_satellites}",
            path=source,
            field="sensors.gnss.float_min_satellites",
        )
    lidar = scenario.sensors.lidar
    if lidar.range_max_m <= lidar.range_min_m:
        raise InputError(
            f"must be > range_min_m ({lidar.range_min_m}), got {lidar.range_max_m}",
            path=source,
            field="sensors.lidar.range_max_m",
        )
    cam = scenario.sensors.camera
    if cam.depth_max_m <= cam.depth_min_m:
        raise InputError(
            f"must be > depth_min_m ({cam.depth_min_m}), got {cam.depth_max_m}",
            path=source,
            field="sensors.camera.depth_max_m",
        )
