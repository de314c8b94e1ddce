"""The report package: CSV files, PNG figures and the HTML page, on real and synthetic data."""

from __future__ import annotations

import csv
import math
import struct
from dataclasses import dataclass, field, replace
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest

from vinenav import geometry
from vinenav.evaluation.evaluate import EstimateEvaluation, EvaluationOptions, evaluate
from vinenav.evaluation.pairs import DeltaUnit
from vinenav.evaluation.stats import Statistics
from vinenav.report import (
    FigureInfo,
    csv_files,
    safe_stem,
    stats_rows,
    write_error_csvs,
    write_figures,
    write_report,
)
from vinenav.report import html as report_html
from vinenav.report.tables import ATE_COLUMNS, RE_COLUMNS, RPE_COLUMNS
from vinenav.types import Trajectory

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
NOISY_NAME = "rgbdslam <b>noisy</b>/run 2"


def _tum(path: Path, name: str) -> Trajectory:
    a = np.loadtxt(path)
    return Trajectory(a[:, 0], a[:, 1:4], a[:, 4:8], name=name)


def _noisy_copy(est: Trajectory, name: str) -> Trajectory:
    """``est`` with 3 mm position noise, moved by a rigid transform (yaw 0.4 rad)."""
    rng = np.random.default_rng(7)
    rot = geometry.yaw_rotation(0.4)
    positions = (est.positions_xyz + rng.normal(0.0, 0.003, est.positions_xyz.shape)) @ rot.T
    quats = geometry.quats_xyzw_from_matrices(rot @ est.rotations)
    return Trajectory(est.stamps_s, positions + np.array([0.3, -0.2, 0.1]), quats, name=name)


def _synthetic(n: int = 200) -> Trajectory:
    """A planar S curve without stamps (about 25 m), heading along the path."""
    t = np.linspace(0.0, 2.0 * np.pi, n)
    xy = np.column_stack((3.0 * t, 3.0 * np.sin(t)))
    heading = np.arctan2(np.gradient(xy[:, 1]), np.gradient(xy[:, 0]))
    rotations = np.stack([geometry.yaw_rotation(float(h)) for h in heading])
    positions = np.column_stack((xy, np.zeros(n)))
    return Trajectory(None, positions, geometry.quats_xyzw_from_matrices(rotations), name="ref")


@dataclass
class Report:
    """Everything one report run wrote."""

    out_dir: Path
    ref: Trajectory
    ests: list[Trajectory]
    options: EvaluationOptions
    evaluations: list[EstimateEvaluation]
    csvs: list[Path]
    figures: list[FigureInfo]
    index: Path


def _write(out_dir: Path, ref: Trajectory, ests: list[Trajectory], options: EvaluationOptions):
    evaluations = [evaluate(ref, est, options) for est in ests]
    csvs = write_error_csvs(evaluations, out_dir)
    figures = write_figures(ref, ests, evaluations, out_dir)
    index = write_report(
        out_dir,
        evaluations,
        figures,
        title="Test report",
        ref_name=ref.name,
        options=options,
        command="vinenav evaluate ref.txt est.txt --out report",
    )
    return Report(out_dir, ref, ests, options, evaluations, csvs, figures, index)


@pytest.fixture(scope="module")
def tum(test_data: Path, tmp_path_factory: pytest.TempPathFactory) -> Report:
    """The TUM freiburg1_xyz reference with rgbdslam and a noisy, moved copy of it."""
    ref = _tum(test_data / "tum_freiburg1_xyz" / "freiburg1_xyz-groundtruth.txt", "groundtruth")
    est = _tum(test_data / "tum_freiburg1_xyz" / "freiburg1_xyz-rgbdslam.txt", "rgbdslam")
    options = EvaluationOptions(rpe_deltas=(0.5, 1.0), rpe_unit=DeltaUnit.METRES)
    out_dir = tmp_path_factory.mktemp("tum_report")
    return _write(out_dir, ref, [est, _noisy_copy(est, NOISY_NAME)], options)


@dataclass
class Snapshot:
    """Copies of input arrays, to show the report functions leave them alone."""

    arrays: list[np.ndarray] = field(default_factory=list)
    copies: list[np.ndarray] = field(default_factory=list)

    def add(self, *arrays: np.ndarray | None) -> None:
        for a in arrays:
            if a is not None:
                self.arrays.append(a)
                self.copies.append(a.copy())

    def unchanged(self) -> bool:
        return all(np.array_equal(a, c) for a, c in zip(self.arrays, self.copies, strict=True))


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory: pytest.TempPathFactory) -> tuple[Report, Snapshot]:
    """No stamps; the second estimate is ten times smaller, so it lacks the longest RPE delta,
    on which the first has a single pair; one RE length is longer than the path."""
    ref = _synthetic()
    rng = np.random.default_rng(3)
    full = Trajectory(
        None, ref.positions_xyz + rng.normal(0.0, 0.05, (len(ref), 3)), ref.quats_xyzw, name="full"
    )
    small = Trajectory(None, 0.1 * ref.positions_xyz, ref.quats_xyzw, name="small")
    options = EvaluationOptions(
        rpe_deltas=(1.0, 0.6 * full.length_m), rpe_unit=DeltaUnit.METRES, re_lengths_m=(2.0, 1e3)
    )
    snapshot = Snapshot()
    for traj in (ref, full, small):
        snapshot.add(traj.positions_xyz, traj.quats_xyzw)
    out_dir = tmp_path_factory.mktemp("synthetic_report")
    report = _write(out_dir, ref, [full, small], options)
    return report, snapshot


class PageParser(HTMLParser):
    """Collects image sources, link targets, every tag, and table cells by table id."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.images: list[str] = []
        self.links: list[str] = []
        self.cells: dict[str, dict[str, dict[str, str]]] = {}
        self._table: str | None = None
        self._row: str | None = None
        self._cell: str | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        self.tags.append(tag)
        if tag == "img":
            self.images.append(unquote(a["src"] or ""))
        elif tag == "a":
            self.links.append(unquote(a["href"] or ""))
        elif tag == "table" and a.get("id"):
            self._table = a["id"]
            self.cells[self._table] = {}
        elif tag == "tr" and self._table and a.get("data-estimate") is not None:
            self._row = a["data-estimate"]
            self.cells[self._table][self._row] = {}
        elif tag == "td" and self._row is not None:
            self._cell = a.get("class") or ""
            self.cells[self._table][self._row][self._cell] = ""

    def handle_endtag(self, tag: str) -> None:
        if tag == "table":
            self._table = None
        elif tag == "tr":
            self._row = None
        elif tag == "td":
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            row = self.cells[self._table][self._row]
            row[self._cell] += data


def _parse(index: Path) -> PageParser:
    parser = PageParser()
    parser.feed(index.read_text(encoding="utf-8"))
    parser.close()
    return parser


def _read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def _rmse(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values))


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{path.name} is not a PNG"
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


@pytest.mark.parametrize("case", ["tum", "synthetic"])
def test_every_figure_is_a_plausible_png(case: str, request: pytest.FixtureRequest) -> None:
    report = request.getfixturevalue("tum") if case == "tum" else request.getfixturevalue(case)[0]
    assert len(report.figures) == 5
    for fig in report.figures:
        path = report.out_dir / fig.filename
        assert path.is_file()
        width, height = _png_size(path)
        assert 400 <= width <= 3000 and 300 <= height <= 4000, (fig.filename, width, height)
        assert 10_000 < path.stat().st_size < 5_000_000
        assert fig.title and fig.caption


def test_page_parses_and_every_image_and_link_exists(tum: Report) -> None:
    page = _parse(tum.index)
    assert sorted(page.images) == sorted(f.filename for f in tum.figures)
    assert all((tum.out_dir / src).is_file() for src in page.images)
    assert page.links, "no CSV links"
    assert all((tum.out_dir / href).is_file() for href in page.links)
    assert sorted(page.links) == sorted(p.name for p in tum.csvs)
    assert not any(src.startswith(("http:", "https:", "/")) for src in page.images + page.links)
    assert "script" not in page.tags and "link" not in page.tags


def test_page_shows_ate_rmse_to_six_decimals(tum: Report) -> None:
    page = _parse(tum.index)
    for ev in tum.evaluations:
        row = page.cells["table-ate"][ev.name]
        assert row["rmse"] == f"{Statistics.of(ev.ate.trans_m).rmse:.6f}"
        assert row["n"] == str(len(ev.ref))
        for key, rel in ev.rpe.items():
            shown = page.cells[f"table-rpe-{key}"][ev.name]["rmse"]
            assert shown == f"{Statistics.of(rel.trans_m).rmse:.6f}"
        for key, seg in ev.re.items():
            cells = page.cells[f"table-re-{key}"][ev.name]
            assert cells["rmse"] == f"{Statistics.of(seg.trans_m).rmse:.6f}"
            assert cells["pct-rmse"] == f"{Statistics.of(seg.trans_pct).rmse:.3f}"


def test_page_shows_command_and_escapes_names(tum: Report) -> None:
    text = tum.index.read_text(encoding="utf-8")
    page = _parse(tum.index)
    assert "b" not in page.tags, "an estimate name was rendered as markup"
    assert "&lt;b&gt;noisy&lt;/b&gt;" in text
    assert NOISY_NAME in page.cells["table-ate"]
    assert "vinenav evaluate ref.txt est.txt --out report" in text


def test_csv_rows_match_the_evaluation(tum: Report) -> None:
    for ev, files in zip(tum.evaluations, csv_files(tum.evaluations), strict=True):
        for file in files:
            header, rows = _read_csv(tum.out_dir / file.filename)
            trans = [float(r["trans_m"]) for r in rows]
            if file.metric == "ate":
                assert tuple(header) == ATE_COLUMNS
                assert len(rows) == len(ev.ref)
                expected = Statistics.of(ev.ate.trans_m).rmse
                assert [float(r["stamp_s"]) for r in rows] == ev.ref.stamps_s.tolist()
            elif file.metric == "rpe":
                assert tuple(header) == RPE_COLUMNS
                assert len(rows) == ev.rpe[file.key].pairs.shape[0]
                expected = Statistics.of(ev.rpe[file.key].trans_m).rmse
            else:
                assert tuple(header) == RE_COLUMNS
                assert len(rows) == ev.re[file.key].pairs.shape[0]
                expected = Statistics.of(ev.re[file.key].trans_m).rmse
            assert abs(_rmse(trans) - expected) <= 1e-12


def test_csv_names_are_safe_and_written(tum: Report) -> None:
    names = [p.name for p in tum.csvs]
    assert len(set(names)) == len(names)
    assert "rgbdslam_ate.csv" in names
    assert "rgbdslam_rpe_0.5.csv" in names and "rgbdslam_re_1.5m.csv" in names
    assert all(p.parent == tum.out_dir and p.is_file() for p in tum.csvs)
    assert "rgbdslam_b_noisy_b_run_2_ate.csv" in names


def test_stats_rows_agree_with_summary(tum: Report) -> None:
    rows = stats_rows(tum.evaluations)
    for k, ev in enumerate(tum.evaluations):
        summary = ev.summary()
        mine = {(r.metric, r.key): r for r in rows if r.index == k}
        assert mine[("ate", "")].trans_m.as_dict() == summary["ate"]
        for key in ev.rpe:
            assert mine[("rpe", key)].trans_m.as_dict() == summary["rpe"][key]
            assert mine[("rpe", key)].angle_deg.as_dict() == summary["rpe_rot_deg"][key]
        for key in ev.re:
            row = mine[("re", key)]
            assert row.trans_pct is not None
            assert row.trans_pct.as_dict() == summary["re_pct"][key]
            assert row.angle_deg.as_dict() == summary["re_yaw_deg"][key]
    order = ["ate", "rpe", "re"]
    metrics = [r.metric for r in rows]
    assert metrics == sorted(metrics, key=order.index)


def test_synthetic_without_stamps(synthetic: tuple[Report, Snapshot]) -> None:
    report, snapshot = synthetic
    full, small = report.evaluations
    long_key = next(k for k in full.rpe if k != "1")
    assert full.rpe[long_key].trans_m.size == 1, "the single-value series is not exercised"
    assert long_key not in small.rpe and small.notes
    header, rows = _read_csv(report.out_dir / "full_ate.csv")
    assert header[0] == "stamp_s" and all(r["stamp_s"] == "" for r in rows)
    _, pairs = _read_csv(report.out_dir / f"full_rpe_{long_key}.csv")
    assert len(pairs) == 1 and pairs[0]["stamp_i_s"] == pairs[0]["stamp_j_s"] == ""
    assert not (report.out_dir / f"small_rpe_{long_key}.csv").exists()
    page = _parse(report.index)
    assert "missing" in page.cells[f"table-rpe-{long_key}"]["small"]
    assert "table-re-1000" not in page.cells
    assert all((report.out_dir / href).is_file() for href in page.links)
    assert snapshot.unchanged(), "an input array was modified"


def test_failed_render_leaves_the_previous_page(tmp_path: Path, synthetic, monkeypatch) -> None:
    report, _ = synthetic
    index = tmp_path / "index.html"
    index.write_text("previous report", encoding="utf-8")

    def broken(context: dict) -> str:
        raise RuntimeError("renderer failed")

    monkeypatch.setattr(report_html, "_render", broken)
    with pytest.raises(RuntimeError, match="renderer failed"):
        write_report(
            tmp_path,
            report.evaluations,
            report.figures,
            title="t",
            ref_name="ref",
            options=report.options,
        )
    assert index.read_text(encoding="utf-8") == "previous report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["index.html"]


@pytest.mark.parametrize(
    ("name", "stem"),
    [
        ("rgbdslam", "rgbdslam"),
        ("../../etc/passwd", "etc_passwd"),
        ("run 1: ORB-SLAM3 (mono)", "run_1_ORB-SLAM3_mono"),
        (".hidden", "hidden"),
        ("", "estimate"),
        ("///", "estimate"),
        ("CON", "_CON"),
        ("nul.txt", "_nul.txt"),
        ("x" * 300, "x" * 80),
    ],
)
def test_safe_stem(name: str, stem: str) -> None:
    assert safe_stem(name) == stem


def test_estimates_with_the_same_safe_stem_get_distinct_csv_files(tum: Report) -> None:
    evaluations = [replace(tum.evaluations[0], name=n) for n in ("a b", "a_b", "A_B", "c")]
    ate_files = [files[0].filename for files in csv_files(evaluations)]
    assert ate_files == ["a_b_ate.csv", "a_b_2_ate.csv", "A_B_3_ate.csv", "c_ate.csv"]


def test_write_figures_needs_one_raw_trajectory_per_evaluation(
    synthetic: tuple[Report, Snapshot], tmp_path: Path
) -> None:
    report, _ = synthetic
    with pytest.raises(ValueError, match="one raw trajectory per evaluation"):
        write_figures(report.ref, report.ests[:1], report.evaluations, tmp_path)
