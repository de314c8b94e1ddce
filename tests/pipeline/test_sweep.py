"""A sweep of 8 seeds on a local Dask cluster; the aggregate lists every run."""

from __future__ import annotations

import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from vinenav.commands.experiment import parse_seeds
from vinenav.errors import InputError
from vinenav.pipeline.experiment_config import DEFAULT_EXPERIMENT, apply_settings, load_experiment
from vinenav.pipeline.sweep import SweepRequest, aggregate, confidence_interval, run_sweep

SHORT = {
    "duration_s": 2.0,
    "camera": False,
    "filters": {"ekf_gps": str(DEFAULT_EXPERIMENT.parents[1] / "thesis_ekf_gps.yaml")},
    "groundtruth_methods": ["lsq"],
    "alignments": ["posyaw"],
    "re_lengths_m": [0.5],
}


class _Cells(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.cells: list[str] = []
        self._in = False

    def handle_starttag(self, tag, attrs):
        self._in = tag == "td"

    def handle_data(self, data):
        if self._in:
            self.cells.append(data.strip())
            self._in = False


def test_eight_seeds_on_a_local_dask_cluster(tmp_path: Path):
    config = apply_settings(load_experiment(DEFAULT_EXPERIMENT), SHORT)
    seeds = parse_seeds("0..7")
    outcome = run_sweep(
        SweepRequest(
            config=config,
            seeds=seeds,
            out_dir=tmp_path / "sweep",
            cache_dir=tmp_path / "cache",
            workers=2,
        )
    )
    assert sorted(outcome.runs) == list(range(8))
    stats = outcome.aggregate["ekf_gps"]["vs_truth"]
    assert stats["n_runs"] == 8
    per_seed = [outcome.runs[s]["estimates"]["ekf_gps"]["vs_truth"]["ate"]["rmse"] for s in seeds]
    assert stats["mean"] == pytest.approx(np.mean(per_seed), rel=1e-12)
    assert stats["ci95_low"] < stats["mean"] < stats["ci95_high"]
    assert len(set(per_seed)) == 8  # different seeds, different noise
    saved = json.loads((tmp_path / "sweep" / "sweep.json").read_text())
    assert saved["seeds"] == list(range(8))
    cells = _Cells()
    cells.feed((tmp_path / "sweep" / "index.html").read_text())
    for seed in range(8):
        assert str(seed) in cells.cells
    for seed in seeds:
        assert (tmp_path / "sweep" / f"seed_{seed}" / "summary.json").is_file()


def test_confidence_interval_and_aggregate_by_hand():
    mean, low, high = confidence_interval(np.array([1.0, 2.0, 3.0]))
    # t(0.975, 2) = 4.302653, s = 1, n = 3
    assert (mean, high - mean) == pytest.approx((2.0, 4.302653 / np.sqrt(3)), rel=1e-6)
    assert low == pytest.approx(2 * mean - high)
    runs = {s: {"estimates": {"a": {"vs_truth": {"ate": {"rmse": float(s)}}}}} for s in (1, 2, 3)}
    assert aggregate(runs)["a"]["vs_truth"]["mean"] == 2.0


def test_bad_seed_lists_are_errors():
    assert parse_seeds("3..5") == [3, 4, 5]
    assert parse_seeds("1,4") == [1, 4]
    for text in ("5..3", "a..b", "x"):
        with pytest.raises(InputError, match="--seeds"):
            parse_seeds(text)
