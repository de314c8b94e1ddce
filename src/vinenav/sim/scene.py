"""A scenario's deterministic world: terrain, layout and PyBullet bodies, from its seed alone.

The same scenario always builds the same scene, so that render workers (:mod:`render_pool`)
hold exact copies of the main process' world. Each component draws from its own generator,
:func:`component_rng` (seed, component name).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from vinenav.sim.layout import Layout, field_bounds, vineyard_layout
from vinenav.sim.scenario import Scenario
from vinenav.sim.terrain import Terrain, make_terrain
from vinenav.sim.world import World, build_world


def component_rng(seed: int, name: str) -> np.random.Generator:
    """The generator of one component, independent of the others, fixed by (seed, name)."""
    return np.random.default_rng([seed, zlib.crc32(name.encode())])


@dataclass
class Scene:
    """The built vineyard of a scenario."""

    terrain: Terrain
    layout: Layout
    world: World


def build_scene(scenario: Scenario, textured: bool | None = None) -> Scene:
    """Terrain, layout and the PyBullet world of ``scenario`` (a DIRECT client of its own),
    textured if the camera is on (or as ``textured`` says)."""
    seed, vineyard = scenario.seed, scenario.vineyard
    terrain = make_terrain(vineyard.terrain, field_bounds(vineyard), component_rng(seed, "terrain"))
    layout = vineyard_layout(vineyard, terrain, component_rng(seed, "layout"))
    if textured is None:
        textured = scenario.sensors.camera.enabled
    world = build_world(terrain, layout, component_rng(seed, "textures"), textured)
    return Scene(terrain, layout, world)
