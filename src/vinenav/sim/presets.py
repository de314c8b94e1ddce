"""The shipped scenarios, ``configs/scenarios/<name>.yaml`` (overrides of the defaults):

- ``thesis_straight``: the thesis' field test (SPEC §8): start 3 m before the first of three
  landmarks 3 m apart, 9 m straight at 0.4 m/s (22.5 s).
- ``row_uturn``: down one alley, a 180° U-turn in the headland into the next alley, back.
- ``row_uturn_short``: the same with 6 m rows (about 38 s instead of 100 s), for quick checks.
- ``serpentine``: four alleys of a five-row block, joined by headland U-turns.
- ``gnss_outage``: the straight drive from headland to headland under a 12 m (30 s at 0.4 m/s)
  overhead canopy section that blocks the sky.
"""

from __future__ import annotations

import functools
from importlib import resources
from pathlib import Path

from vinenav.errors import InputError
from vinenav.sim.scenario import Scenario
from vinenav.sim.scenario_files import load_scenario

SCENARIOS_DIR = Path(str(resources.files("vinenav") / "configs" / "scenarios"))
"""The shipped scenario files, one per preset (package data)."""
PRESETS: tuple[str, ...] = tuple(sorted(p.stem for p in SCENARIOS_DIR.glob("*.yaml")))
"""The names of the shipped scenarios."""


@functools.cache
def preset(name: str) -> Scenario:
    """The shipped scenario ``name`` (read once; scenarios are immutable).

    Raises:
        InputError: unknown name (the known ones are listed).
    """
    if name not in PRESETS:
        raise InputError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}", field="preset")
    return load_scenario(SCENARIOS_DIR / f"{name}.yaml")
