"""Sweeps of the shipped experiment, camera on, on a local Dask cluster and on a scheduler
address; the aggregate and the page hold every run's numbers."""

from __future__ import annotations

import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as scipy_stats

from vinenav.commands.experiment import parse_seeds
from vinenav.errors import InputError
from vinenav.evaluation.result import SCHEMA_VERSION, ExperimentResult
from vinenav.pipeline.experiment_config import DEFAULT_EXPERIMENT, apply_settings, load_experiment
from vinenav.pipeline.sweep import SweepRequest, aggregate, confidence_interval, run_sweep
from vinenav.report.sweep_page import sweep_rows

# The shipped experiment as it is (camera on, all three filters), only shorter.
SHORT = {
    "duration_s": 2.0,
    "groundtruth_methods": ["lsq"],
    "alignments": ["posyaw"],
    "re_lengths_m": [0.5],
}
FILTERS = ("ekf_gps", "ekf_vo", "ekf_fused")


class _Rows(HTMLParser):
    """The body rows of every table: ``rows[table][row]`` is the list of cell texts."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[list[list[str]]] = []
        self._body = False

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.rows.append([])
        elif tag == "tbody":
            self._body = True
        elif tag == "tr" and self._body:
            self.rows[-1].append([])

    def handle_endtag(self, tag):
        if tag == "tbody":
            self._body = False

    def handle_data(self, data):
        if self._body and self.rows[-1] and data.strip():
            self.rows[-1][-1].append(data.strip())


def _ate(outcome, seed: int, name: str) -> float:
    return outcome.runs[seed].ate_rmse(name, "truth")


def _check_sweep(outcome, seeds: list[int], out: Path) -> None:
    assert sorted(outcome.runs) == seeds
    for seed in seeds:
        estimates = outcome.runs[seed].estimates
        assert set(FILTERS) | {"vo", "gnss"} <= set(estimates)  # the camera ran: VO exists
        assert (out / f"seed_{seed}" / "summary.json").is_file()
    # 2 s of the thesis drive (0.8 m): RTK GNSS ~2 cm, VO and the filters a few millimetres.
    for name, (low, high) in {
        "gnss": (0.005, 0.05),
        "vo": (2e-4, 0.02),
        "ekf_gps": (0.002, 0.04),
        "ekf_vo": (2e-4, 0.02),
        "ekf_fused": (2e-4, 0.04),
    }.items():
        per_seed = np.array([_ate(outcome, s, name) for s in seeds])
        assert np.all((per_seed > low) & (per_seed < high)), (name, per_seed)
        assert len(set(per_seed.tolist())) == len(seeds)  # different seeds, different noise
        stats = outcome.aggregate[name]["vs_truth"]
        half = scipy_stats.t.ppf(0.975, len(seeds) - 1) * per_seed.std(ddof=1) / np.sqrt(len(seeds))
        assert stats["n_runs"] == len(seeds)
        assert stats["mean"] == pytest.approx(per_seed.mean(), rel=1e-12)
        assert stats["ci95_high"] - stats["mean"] == pytest.approx(half, rel=1e-9)
        assert stats["mean"] - stats["ci95_low"] == pytest.approx(half, rel=1e-9)
        assert (stats["min"], stats["max"]) == (per_seed.min(), per_seed.max())
    saved = json.loads((out / "sweep.json").read_text())
    assert saved["seeds"] == seeds
    assert saved["aggregate"] == json.loads(json.dumps(outcome.aggregate))
    page = _Rows()
    page.feed((out / "index.html").read_text())
    names, _ = sweep_rows(outcome.runs, "vs_truth")
    keys = sorted({k for by_key in outcome.aggregate.values() for k in by_key})
    truth_table = page.rows[keys.index("vs_truth")]
    assert [row[0] for row in truth_table] == [str(s) for s in seeds]
    for seed, row in zip(seeds, truth_table, strict=True):
        assert row[1:] == [f"{_ate(outcome, seed, n):.4f}" for n in names]


def test_eight_seeds_camera_on_on_a_local_dask_cluster(tmp_path: Path):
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
    _check_sweep(outcome, seeds, tmp_path / "sweep")


def test_a_scheduler_address_runs_the_camera_too(tmp_path: Path):
    from dask.distributed import LocalCluster

    config = apply_settings(load_experiment(DEFAULT_EXPERIMENT), SHORT)
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster:
        outcome = run_sweep(
            SweepRequest(
                config=config,
                seeds=[3, 9],
                out_dir=tmp_path / "sweep",
                cache_dir=tmp_path / "cache",
                scheduler=cluster.scheduler_address,
            )
        )
    _check_sweep(outcome, [3, 9], tmp_path / "sweep")


def test_confidence_interval_and_aggregate_by_hand():
    mean, low, high = confidence_interval(np.array([1.0, 2.0, 3.0]))
    # t(0.975, 2) = 4.302653, s = 1, n = 3
    assert (mean, high - mean) == pytest.approx((2.0, 4.302653 / np.sqrt(3)), rel=1e-6)
    assert low == pytest.approx(2 * mean - high)
    runs = {
        s: ExperimentResult.from_json(
            {
                "schema_version": SCHEMA_VERSION,
                "experiment": "by hand",
                "primary_alignment": "posyaw",
                "reference": "truth",
                "plan": {},
                "estimates": {"a": {"vs_truth": {"ate": {"rmse": float(s)}, "re": {}, "re_pct": {},
                                                 "n": 3}}},
            }
        )
        for s in (1, 2, 3)
    }  # fmt: skip
    assert aggregate(runs)["a"]["vs_truth"]["mean"] == 2.0


def test_bad_seed_lists_are_errors():
    assert parse_seeds("3..5") == [3, 4, 5]
    assert parse_seeds("1,4") == [1, 4]
    for text in ("5..3", "a..b", "x"):
        with pytest.raises(InputError, match="--seeds"):
            parse_seeds(text)


def test_a_filter_file_edited_during_a_sweep_stops_it_by_name(tmp_path: Path) -> None:
    """The fingerprints taken at the start hold every file the experiment reads; a seed that
    would run on an edited copy refuses, naming the file, instead of mixing two versions."""
    from vinenav.pipeline.experiment_setup import resolve_setup
    from vinenav.pipeline.sweep import check_unchanged, input_fingerprints

    shipped = load_experiment(DEFAULT_EXPERIMENT)
    shipped_gps = next(
        p for p in resolve_setup(shipped).inputs() if p and p.stem == "thesis_ekf_gps"
    )
    params = tmp_path / "my_gps.yaml"
    params.write_text(shipped_gps.read_text())
    config = shipped.model_copy(update={"filters": {"ekf_gps": params}})
    fingerprints = input_fingerprints(config)
    assert str(params) in fingerprints
    read = {Path(p).name for p in fingerprints}
    # the robot description and its front-end files are read; its own filters are replaced
    assert {"husky_sim.yaml", "navsat_rtk.yaml", "husky_wheel.yaml"} <= read
    assert not {"thesis_ekf_vo.yaml", "fused.yaml"} & read
    check_unchanged(fingerprints)  # nothing changed yet
    params.write_text(params.read_text() + "\n# tuned while the sweep ran\n")
    with pytest.raises(InputError, match="changed after the sweep started") as caught:
        check_unchanged(fingerprints)
    assert caught.value.path == str(params)
    params.unlink()
    with pytest.raises(InputError, match="changed after the sweep started"):
        check_unchanged(fingerprints)
