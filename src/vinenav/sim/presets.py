"""The shipped scenarios (also in ``configs/scenarios/<name>.yaml``), as overrides of the defaults.

- ``thesis_straight``: the thesis' field test (SPEC §8): start 3 m before the first of three
  landmarks 3 m apart, 9 m straight at 0.4 m/s (22.5 s).
- ``row_uturn``: down one alley, a 180° U-turn in the headland into the next alley, back.
- ``row_uturn_short``: the same with 6 m rows (about 38 s instead of 100 s), for quick checks.
- ``serpentine``: four alleys of a five-row block, joined by headland U-turns.
- ``gnss_outage``: the straight drive from headland to headland under a 12 m (30 s at 0.4 m/s)
  overhead canopy section that blocks the sky.
"""

from __future__ import annotations

from typing import Any

from vinenav.errors import InputError
from vinenav.sim.scenario import Scenario
from vinenav.sim.scenario_files import scenario_from_dict

PRESETS: dict[str, dict[str, Any]] = {
    "thesis_straight": {
        "name": "thesis_straight",
        "duration_s": 22.5,
        "plan": {"kind": "straight", "speed_m_s": 0.4, "distance_m": 9.0},
    },
    "row_uturn": {
        "name": "row_uturn",
        "vineyard": {"rows": {"count": 3, "length_m": 20.0}},
        "plan": {"kind": "serpentine", "passes": 2, "speed_m_s": 0.5},
    },
    "row_uturn_short": {
        "name": "row_uturn_short",
        "vineyard": {"rows": {"count": 3, "length_m": 6.0}},
        "plan": {"kind": "serpentine", "passes": 2, "speed_m_s": 0.5},
    },
    "serpentine": {
        "name": "serpentine",
        "vineyard": {"rows": {"count": 5, "length_m": 20.0}},
        "plan": {"kind": "serpentine", "passes": 4, "speed_m_s": 0.6},
    },
    "gnss_outage": {
        "name": "gnss_outage",
        "vineyard": {"canopy_cover": [{"gap": 0, "x_start_m": 6.0, "x_end_m": 18.0}]},
        "plan": {"kind": "straight", "start_x_m": -4.0, "distance_m": 38.0, "speed_m_s": 0.4},
    },
}


def preset(name: str) -> Scenario:
    """The shipped scenario ``name``.

    Raises:
        InputError: unknown name (the known ones are listed).
    """
    if name not in PRESETS:
        raise InputError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}", field="preset")
    return scenario_from_dict(PRESETS[name], f"preset {name}")
