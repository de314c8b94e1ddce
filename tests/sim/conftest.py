"""A built thesis vineyard shared by the sensor tests (PyBullet DIRECT, no rendering needed)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from vinenav.sim.layout import Layout
from vinenav.sim.presets import preset
from vinenav.sim.scenario import Scenario
from vinenav.sim.scene import build_scene
from vinenav.sim.terrain import Terrain
from vinenav.sim.world import World


@dataclass
class BuiltWorld:
    scenario: Scenario
    terrain: Terrain
    layout: Layout
    world: World


def build(scenario: Scenario) -> BuiltWorld:
    scene = build_scene(scenario)
    return BuiltWorld(scenario, scene.terrain, scene.layout, scene.world)


@pytest.fixture(scope="session")
def thesis_world() -> Iterator[BuiltWorld]:
    built = build(preset("thesis_straight"))
    yield built
    built.world.close()
