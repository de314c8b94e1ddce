"""Scenarios as YAML: validated from a mapping or a file (every error one :class:`InputError`
naming the field, :mod:`vinenav.sim.checks`), and written back so that they load equal."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from vinenav.errors import InputError, validated
from vinenav.io.yaml_files import load_yaml
from vinenav.sim.checks import check_scenario
from vinenav.sim.scenario import Scenario


def scenario_from_dict(data: Any, source: str = "scenario") -> Scenario:
    """Validate a mapping (as read from YAML) into a checked :class:`Scenario`.

    Raises:
        InputError: naming ``source`` and the first offending field, e.g.
            ``scenario.yaml: field 'vineyard.rows.spacing_m': must be > 0, got -1``.
    """
    if not isinstance(data, dict):
        raise InputError(f"a scenario must be a mapping, got {type(data).__name__}", path=source)
    scenario = validated(Scenario, data, source)
    check_scenario(scenario, source)
    return scenario


def load_scenario(path: Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    return scenario_from_dict(load_yaml(path, "scenario"), str(path))


def scenario_yaml(scenario: Scenario) -> str:
    """The scenario as YAML text (every field, defaults included); it loads back equal."""
    return yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False)
