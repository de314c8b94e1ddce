"""``vinenav simulate``: a scenario (file or preset) with command-line overrides → a recording."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from vinenav.errors import InputError
from vinenav.output_files import Output, bag_kind, check_outputs
from vinenav.sim.presets import preset
from vinenav.sim.scenario import Scenario
from vinenav.sim.scenario_files import load_scenario, scenario_from_dict

if TYPE_CHECKING:
    from vinenav.sim.runner import ProgressCallback, RunSummary, SampleSink

MAX_DEFAULT_JOBS = 3


@dataclass(frozen=True)
class SimulateRequest:
    """What to simulate and where to record it.

    Attributes:
        out: the rosbag2 directory to create (must not exist).
        scenario_path: a scenario YAML file; exclusive with ``preset``.
        preset: a shipped scenario name (``thesis_straight``, ``row_uturn``, ``row_uturn_short``,
            ``serpentine``, ``gnss_outage``); the default when neither is given is
            ``thesis_straight``.
        seed: overrides the scenario's seed.
        duration_s: overrides the scenario's duration, simulated seconds.
        camera: ``False`` switches the RGB-D camera off, ``True`` on; ``None`` keeps the scenario's.
        jobs: camera render worker processes; ``None``: one per CPU core, at most
            :data:`MAX_DEFAULT_JOBS`; 0 renders in the main process. The bag does not depend on it.
        overwrite: replace an existing ``out`` written by an earlier simulation.
    """

    out: Path
    scenario_path: Path | None = None
    preset: str | None = None
    seed: int | None = None
    duration_s: float | None = None
    camera: bool | None = None
    jobs: int | None = None
    overwrite: bool = False


def resolve_scenario(request: SimulateRequest) -> tuple[Scenario, str]:
    """The scenario of ``request`` with its overrides applied, and the name of its source."""
    if request.scenario_path is not None and request.preset is not None:
        raise InputError("give a scenario file or --preset, not both", field="preset")
    if request.scenario_path is not None:
        source = str(request.scenario_path)
        scenario = load_scenario(request.scenario_path)
    else:
        name = request.preset or "thesis_straight"
        source = f"preset {name}"
        scenario = preset(name)
    data = scenario.model_dump(mode="json")
    if request.seed is not None:
        data["seed"] = request.seed
    if request.duration_s is not None:
        data["duration_s"] = request.duration_s
    if request.camera is not None:
        data["sensors"]["camera"]["enabled"] = request.camera
    return scenario_from_dict(data, source), source


def check_request(request: SimulateRequest) -> tuple[Scenario, str]:
    """The scenario of ``request`` and its source, once its scenario and output are checked.

    Raises:
        InputError: as :func:`run_simulate`.
    """
    scenario, source = resolve_scenario(request)
    check_outputs(
        [Output("--out", request.out, kind=bag_kind("simulate"))],
        [request.scenario_path],
        overwrite=request.overwrite,
    )
    return scenario, source


def run_simulate(
    request: SimulateRequest,
    on_progress: ProgressCallback | None = None,
    sinks: Sequence[SampleSink] = (),
) -> RunSummary:
    """Simulate and record; ``on_progress(done_s, total_s)`` is called as simulated time goes.

    ``sinks`` get every message beside the bag (``vinenav simulate --live`` publishes there).

    Raises:
        InputError: a bad scenario (naming the field), or an ``out`` that exists (without
            ``overwrite``), holds the scenario file or cannot be written.
    """
    scenario, source = check_request(request)
    from vinenav.sim.runner import run_scenario  # PyBullet and OpenCV only once the input is valid

    jobs = request.jobs if request.jobs is not None else min(os.cpu_count() or 1, MAX_DEFAULT_JOBS)
    return run_scenario(
        scenario,
        request.out,
        source=source,
        on_progress=on_progress,
        jobs=jobs,
        overwrite=request.overwrite,
        sinks=sinks,
    )
