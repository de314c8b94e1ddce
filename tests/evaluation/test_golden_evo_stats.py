"""The statistics evo printed for the shipped real trajectories (``expected_evo_stats.json``)."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.evaluate import EvaluationOptions
from vinenav.evaluation.pairs import DeltaUnit
from vinenav.pipeline.evaluate import EvaluateRequest, run_evaluate

UNITS = {
    "f": DeltaUnit.FRAMES,
    "m": DeltaUnit.METRES,
    "r": DeltaUnit.RADIANS,
    "d": DeltaUnit.DEGREES,
}


def options_from_evo_command(command: str) -> tuple[EvaluationOptions, str, str]:
    """The vinenav options equivalent to an ``evo_ape``/``evo_rpe`` command line."""
    words = shlex.split(command)
    align = AlignMethod.SE3 if "-a" in words else AlignMethod.NONE
    if words[0] == "evo_ape":
        return EvaluationOptions(align=align, re_lengths_m=()), "ate", ""
    delta = words[words.index("-d") + 1]
    unit = UNITS[words[words.index("-u") + 1]]
    options = EvaluationOptions(
        align=align, rpe_deltas=(float(delta),), rpe_unit=unit, re_lengths_m=()
    )
    return options, "rpe", f"{float(delta):g}"


def golden_cases(folder: Path) -> list[dict[str, object]]:
    return json.loads((folder / "expected_evo_stats.json").read_text())["cases"]


def test_every_golden_case_matches(shared_data: Path):
    folder = shared_data / "evo"
    cases = golden_cases(folder)
    assert len(cases) == 3
    for case in cases:
        options, metric, key = options_from_evo_command(case["command"])
        request = EvaluateRequest(
            folder / case["ref"], [folder / case["est"]], fmt=case["format"], options=options
        )
        summary = next(iter(run_evaluate(request).summary["estimates"].values()))
        stats = summary[metric][key] if key else summary[metric]
        for name, expected in case["stats"].items():
            assert stats[name] == pytest.approx(expected, rel=1e-9), (case["command"], name)
