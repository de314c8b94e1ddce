"""The experiment page on synthetic runs whose errors are known: tables, figures, conclusion."""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest

from tests.synthetic import noisy, transformed
from vinenav import geometry
from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.evaluate import EstimateEvaluation, EvaluationOptions, evaluate
from vinenav.evaluation.result import reference_key
from vinenav.evaluation.stats import Statistics
from vinenav.report.conclusion import RTK_LEVEL_BOUND_M, conclusion_sentences, most_accurate_filter
from vinenav.report.experiment_data import ExperimentReportData, Series
from vinenav.report.experiment_figures import fix_state_fractions
from vinenav.report.experiment_page import write_experiment_report
from vinenav.report.thesis_tables import THESIS_ATE, THESIS_RE, ordered_estimates
from vinenav.types import Trajectory

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
RATE_HZ = 20.0
SPEED_MPS = 0.4
DURATION_S = 22.5  # 9 m at 0.4 m/s, as the thesis' field run
T0_S = 500.0
LANDMARKS_XY = np.array([[3.0, 0.9], [6.0, 0.9], [9.0, 0.9]])
ALIGNMENTS = (AlignMethod.POSYAW, AlignMethod.SE3)
VO_SCALE_ERROR = 0.03  # the raw VO over-estimates distance by 3 %
DEFAULT_SIGMAS = {"ekf_gps": 0.02, "ekf_fused": 0.01, "gnss": 0.03, "lidar_lsq": 0.01}


def thesis_drive() -> Trajectory:
    """The true pose: 9 m along x at 0.4 m/s with a gentle 0.1 m weave, heading along the path."""
    t = T0_S + np.arange(int(DURATION_S * RATE_HZ) + 1) / RATE_HZ
    s = t - T0_S
    xy = np.column_stack((SPEED_MPS * s, 0.1 * np.sin(2.0 * np.pi * s / 15.0)))
    heading = np.arctan2(np.gradient(xy[:, 1]), np.gradient(xy[:, 0]))
    rotations = np.stack([geometry.yaw_rotation(float(h)) for h in heading])
    positions = np.column_stack((xy, np.zeros(t.size)))
    return Trajectory(t, positions, geometry.quats_xyzw_from_matrices(rotations), name="truth")


def _scaled(traj: Trajectory, scale: float, name: str) -> Trajectory:
    """``traj`` stretched about its first pose: a drift of ``scale − 1`` of the distance."""
    start = traj.positions_xyz[0]
    positions = start + scale * (traj.positions_xyz - start)
    return Trajectory(traj.stamps_s, positions, traj.quats_xyzw, name=name)


def _odom_frame(traj: Trajectory, name: str) -> Trajectory:
    """``traj`` expressed in a frame turned by 0.6 rad and shifted, as an odom frame would be."""
    return transformed(traj, geometry.yaw_rotation(0.6), np.array([-2.0, 1.5, 0.0]), name=name)


def synthetic_trajectories(
    sigmas: dict[str, float], rng: np.random.Generator
) -> tuple[dict[str, Trajectory], dict[str, Trajectory]]:
    """References and estimates with known errors: ``sigmas`` gives the position noise (m)
    of the noisy ones; ``vo`` drifts by :data:`VO_SCALE_ERROR`, ``ekf_vo`` by half of it."""
    truth = thesis_drive()
    sig = {**DEFAULT_SIGMAS, **sigmas}

    def jitter(name: str, traj: Trajectory = truth) -> Trajectory:
        return noisy(traj, rng, sigma_m=sig[name], sigma_rad=0.002, name=name)

    references = {
        "truth": truth,
        "lidar_lsq": jitter("lidar_lsq"),
        "lidar_thesis": noisy(truth, rng, sigma_m=0.08, sigma_rad=0.002, name="lidar_thesis"),
    }
    vo = noisy(_scaled(truth, 1.0 + VO_SCALE_ERROR, "vo"), rng, 0.001, 0.0002, name="vo")
    ekf_vo = _scaled(truth, 1.0 + VO_SCALE_ERROR / 2.0, "ekf_vo")
    wheel = _scaled(truth, 1.08, "wheel")
    estimates = {
        "ekf_gps": jitter("ekf_gps"),
        "ekf_vo": noisy(ekf_vo, rng, 0.002, 0.0005, name="ekf_vo"),
        "ekf_fused": jitter("ekf_fused"),
        "wheel": _odom_frame(wheel, "wheel"),
        "vo": _odom_frame(vo, "vo"),
        "gnss": jitter("gnss"),
    }
    return references, estimates


def evaluate_all(
    references: dict[str, Trajectory], estimates: dict[str, Trajectory]
) -> dict[str, dict[str, dict[str, EstimateEvaluation]]]:
    """Every estimate against every reference for posyaw and se3; the LiDAR references are
    also evaluated against the truth."""
    result: dict[str, dict[str, dict[str, EstimateEvaluation]]] = {}
    for ref_name, ref in references.items():
        ests = dict(estimates)
        if ref_name == "truth":
            ests.update({n: t for n, t in references.items() if n != "truth"})
        result[ref_name] = {}
        for align in ALIGNMENTS:
            options = EvaluationOptions(align=align, rpe_deltas=())
            result[ref_name][align.value] = {n: evaluate(ref, t, options) for n, t in ests.items()}
    return result


def _gnss_series() -> Series:
    """5 Hz fixes over the run: RTK fixed, then float, single, a 3 s silence, then fixed."""
    stamps = T0_S + np.arange(0.0, DURATION_S, 0.2)
    quality = np.full(stamps.size, 4.0)
    s = stamps - T0_S
    quality[(s >= 8.0) & (s < 11.0)] = 5.0
    quality[(s >= 11.0) & (s < 13.0)] = 1.0
    keep = (s < 15.0) | (s >= 18.0)
    return Series(stamps[keep], quality[keep])


def _vo_series(rng: np.random.Generator) -> tuple[Series, np.ndarray]:
    stamps = T0_S + np.arange(0.0, DURATION_S, 1.0 / 15.0)
    inliers = np.clip(rng.normal(140.0, 20.0, stamps.size), 20.0, None).round()
    lost = np.array([60, 61, 200])
    inliers[lost] = 0.0
    return Series(stamps, inliers), stamps[lost]


FILTER_COUNTS = {
    "ekf_gps": {
        "gnss": {"fused": 112, "rejected": 3, "skipped": 0},
        "wheel": {"fused": 450, "rejected": 0, "skipped": 1},
        "imu": {"fused": 2250, "rejected": 0, "skipped": 0},
    },
    "ekf_fused": {
        "gnss": {"fused": 110, "rejected": 5, "skipped": 0},
        "vo": {"fused": 330, "rejected": 7, "skipped": 0, "lost": 3},
    },
}


def synthetic_experiment(
    sigmas: dict[str, float] | None = None,
    *,
    seed: int = 3,
    truth: bool = True,
    gnss: bool = True,
    vo: bool = True,
    thesis_tables: bool = True,
    reverse_order: bool = False,
) -> ExperimentReportData:
    """A complete record of a synthetic thesis-like run, with parts optionally left out.

    ``reverse_order`` gives the dictionaries in reverse insertion order, so that nothing on the
    page may depend on it.
    """
    rng = np.random.default_rng(seed)
    references, estimates = synthetic_trajectories(sigmas or {}, rng)
    if not gnss:
        estimates = {n: t for n, t in estimates.items() if n not in ("ekf_gps", "gnss")}
    if not vo:
        estimates = {n: t for n, t in estimates.items() if n not in ("ekf_vo", "vo")}
    if not truth:
        references = {n: t for n, t in references.items() if n != "truth"}
    evaluations = evaluate_all(references, estimates)
    if reverse_order:
        estimates = dict(reversed(list(estimates.items())))
        evaluations = {
            r: {a: dict(reversed(list(evs.items()))) for a, evs in by_align.items()}
            for r, by_align in reversed(list(evaluations.items()))
        }
    vo_series, lost = _vo_series(rng) if vo else (None, np.zeros(0))
    return ExperimentReportData(
        title="Thesis replica <synthetic>",
        description="A synthetic 9 m drive at 0.4 m/s past three landmarks, errors known.",
        landmarks_xy=LANDMARKS_XY,
        references=references,
        estimates=estimates,
        evaluations=evaluations,
        primary_alignment="posyaw",
        gnss_fix_quality=_gnss_series() if gnss else None,
        vo_inliers=vo_series,
        vo_lost_stamps_s=lost,
        filter_counts=FILTER_COUNTS if gnss else {},
        stage_seconds={"simulate": 41.25, "odometry": 3.5, "fusion": 2.0, "evaluate": 0.25},
        notes=["lidar_thesis: 2 scans without any landmark were skipped"],
        thesis_tables=thesis_tables,
        gnss_filters=("ekf_gps", "ekf_fused") if gnss else (),
    )


# --- a strict reading of the page --------------------------------------------------------------

VOID = frozenset({"meta", "img", "br", "hr", "link", "input", "col"})


@dataclass
class Row:
    table: str
    group: str
    attrs: dict[str, str]
    cells: list[str] = field(default_factory=list)


class Page(HTMLParser):
    """Checks that every element is closed in order; collects images, table rows, ids, text."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.images: list[str] = []
        self.ids: set[str] = set()
        self.rows: list[Row] = []
        self.text: list[str] = []
        self.conclusion = ""
        self._table = ""
        self._group = ""
        self._cell: list[str] | None = None
        self._in_conclusion = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        if "id" in a:
            assert a["id"] not in self.ids, f"duplicate id {a['id']}"
            self.ids.add(a["id"])
        if tag not in VOID:
            self.stack.append(tag)
        if tag == "img":
            self.images.append(a["src"])
        elif tag == "table":
            self._table = a.get("id", "")
        elif tag == "tbody":
            self._group = a.get("data-group", "")
        elif tag == "tr":
            self.rows.append(Row(self._table, self._group, a))
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "section" and a.get("id") == "conclusion":
            self._in_conclusion = True

    def handle_endtag(self, tag: str) -> None:
        if tag in VOID:
            return
        assert self.stack and self.stack[-1] == tag, f"</{tag}> closes {self.stack[-1:]}"
        self.stack.pop()
        if tag in ("td", "th") and self._cell is not None:
            self.rows[-1].cells.append(" ".join("".join(self._cell).split()))
            self._cell = None
        elif tag == "section":
            self._in_conclusion = False

    def handle_data(self, data: str) -> None:
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)
        if self._in_conclusion:
            self.conclusion += data

    def row(self, table: str, group: str, **attrs: str) -> Row:
        found = [
            r
            for r in self.rows
            if r.table == table
            and r.group == group
            and all(r.attrs.get(f"data-{k}") == v for k, v in attrs.items())
        ]
        assert len(found) == 1, f"{len(found)} rows in {table}/{group} with {attrs}"
        return found[0]


def read_page(index: Path) -> Page:
    page = Page()
    page.feed(index.read_text(encoding="utf-8"))
    page.close()
    assert page.stack == [], f"unclosed elements {page.stack}"
    return page


def png_size(path: Path) -> tuple[int, int]:
    """Width and height of a PNG, after checking its signature and IHDR chunk."""
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{path.name} is not a PNG"
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def _stats_cells(stats: Statistics) -> list[str]:
    return [
        f"{v:.6f}" for v in (stats.rmse, stats.mean, stats.median, stats.std, stats.min, stats.max)
    ]


@pytest.fixture(scope="module")
def full(tmp_path_factory: pytest.TempPathFactory) -> tuple[ExperimentReportData, Path, Page]:
    data = synthetic_experiment()
    out = tmp_path_factory.mktemp("experiment")
    index = write_experiment_report(out, data)
    return data, index, read_page(index)


def _ate(ev: EstimateEvaluation) -> Statistics:
    return Statistics.of(ev.ate.trans_m)


def test_page_is_well_formed_and_every_image_is_a_png(full) -> None:
    data, index, page = full
    assert page.images, "the page shows no figure"
    assert len(page.images) == len(set(page.images))
    for src in page.images:
        assert "/" not in src and not src.startswith(("http", "file:")), src
        width, height = png_size(index.parent / unquote(src))
        assert width > 300 and height > 150
    # raw + (aligned, statistics, ATE over time) per reference + GNSS + VO
    assert len(page.images) == 1 + 3 * len(data.references) + 2
    assert not list(index.parent.glob(".*.tmp")), "a temporary file was left behind"
    assert "Thesis replica &lt;synthetic&gt;" in index.read_text(encoding="utf-8")


def test_table2_holds_every_evaluation_with_6_decimals(full) -> None:
    data, _, page = full
    for reference, by_align in data.evaluations.items():
        for name, ev in by_align["posyaw"].items():
            row = page.row("table2", reference_key(reference), estimate=name)
            assert row.cells[1] == str(ev.ate.trans_m.size)
            assert row.cells[2:8] == _stats_cells(_ate(ev)), (reference, name)
    groups = [r.group for r in page.rows if r.table == "table2" and r.attrs.get("data-estimate")]
    assert list(dict.fromkeys(groups)) == ["vs_truth", "vs_lidar", "vs_lidar_thesis"]
    names = [
        r.attrs["data-estimate"]
        for r in page.rows
        if r.table == "table2" and r.group == "vs_truth" and "data-estimate" in r.attrs
    ]
    assert names == [
        "ekf_gps",
        "ekf_vo",
        "ekf_fused",
        "wheel",
        "vo",
        "gnss",
        "lidar_lsq",
        "lidar_thesis",
    ]


def test_table3_holds_the_re_at_each_length(full) -> None:
    data, _, page = full
    for length in ("0.5", "1", "1.5"):
        for reference, by_align in data.evaluations.items():
            for name, ev in by_align["posyaw"].items():
                row = page.row(f"table3-{length}", reference_key(reference), estimate=name)
                expected = _stats_cells(Statistics.of(ev.re[length].trans_m))
                assert row.cells[2:8] == expected, (length, reference, name)


def test_thesis_numbers_are_printed_beside(full) -> None:
    _, _, page = full
    gps = page.row("table2", "thesis", thesis="GPS")
    assert gps.cells[2:8] == [f"{v:.6f}" for v in THESIS_ATE["GPS"].columns()]
    assert gps.cells[2] == "1.411699"
    vo_05 = page.row("table3-0.5", "thesis", thesis="VO")
    assert vo_05.cells[2] == "0.835691"
    assert vo_05.cells[2:8] == [f"{v:.6f}" for v in THESIS_RE["0.5"]["VO"].columns()]
    # beside vinenav's own counterparts, for every reference
    for group in ("vs_truth", "vs_lidar", "vs_lidar_thesis"):
        assert page.row("table2", group, estimate="ekf_gps").cells[-1] == "1.411699"
        assert page.row("table3-1.5", group, estimate="ekf_vo").cells[-1] == "1.729689"
        assert page.row("table2", group, estimate="wheel").cells[-1] == ""
    assert "against the thesis' LiDAR reference on the real field run" in "".join(page.text)


def test_other_alignments_timings_and_counts(full) -> None:
    data, _, page = full
    row = page.row("by-alignment", "", estimate="ekf_fused")
    columns = [(r, a) for r in ("truth", "lidar_lsq", "lidar_thesis") for a in ("posyaw", "se3")]
    expected = [f"{_ate(data.evaluations[r][a]['ekf_fused']).rmse:.6f}" for r, a in columns]
    assert row.cells[1:] == expected
    lidar = page.row("by-alignment", "", estimate="lidar_lsq").cells[1:]
    assert lidar[2:] == ["—"] * 4  # the LiDAR references are only compared with the truth
    assert page.row("stage-timing", "", stage="simulate").cells == ["simulate", "41.25"]
    total = [r for r in page.rows if r.table == "stage-timing" and r.attrs.get("class") == "total"]
    assert total[0].cells == ["total", "47.00"]
    vo = page.row("filter-counts", "", filter="ekf_fused", sensor="vo")
    assert vo.cells[2:] == ["330", "7", "0", "3"]
    gnss = page.row("filter-counts", "", filter="ekf_gps", sensor="gnss")
    assert gnss.cells[2:] == ["112", "3", "0", "—"]
    assert "338 frames, 3 lost" in "".join(page.text)


def test_conclusion_on_the_page_is_computed_from_the_numbers(full) -> None:
    data, _, page = full
    truth = data.evaluations["truth"]["posyaw"]
    assert page.conclusion.strip().startswith("Conclusion")
    text = " ".join(page.conclusion.split())
    assert "ekf_fused is the most accurate filter against the true pose" in text
    assert f"{_ate(truth['ekf_fused']).rmse:.3g} m" in text
    assert f"{_ate(truth['lidar_lsq']).rmse:.3g} m (lidar_lsq)" in text
    assert f"{_ate(truth['lidar_thesis']).rmse:.3g} m (lidar_thesis)" in text
    assert "1.41 m and 1.39 m" in text


def _sentences(**kwargs: object) -> tuple[ExperimentReportData, list[str]]:
    data = synthetic_experiment(**kwargs)  # type: ignore[arg-type]
    return data, conclusion_sentences(data)


@pytest.mark.parametrize(
    ("sigmas", "best", "reverse"),
    [
        ({"ekf_fused": 0.005, "ekf_gps": 0.03}, "ekf_fused", False),
        ({"ekf_fused": 0.04, "ekf_gps": 0.005}, "ekf_gps", True),
        ({"ekf_fused": 0.04, "ekf_gps": 0.005}, "ekf_gps", False),
    ],
)
def test_conclusion_names_the_really_most_accurate_filter(sigmas, best, reverse) -> None:
    data, sentences = _sentences(sigmas=sigmas, reverse_order=reverse)
    truth = data.evaluations["truth"]["posyaw"]
    rmses = {n: _ate(ev).rmse for n, ev in truth.items() if n.startswith("ekf_")}
    assert min(rmses, key=rmses.__getitem__) == best  # the data are what the case says
    assert most_accurate_filter(truth) == (best, rmses[best])
    assert sentences[0].startswith(f"{best} is the most accurate filter against the true pose")
    runner = sorted(rmses, key=rmses.__getitem__)[1]
    assert f"next best, {runner} ({rmses[runner] - rmses[best]:.3g} m" in sentences[0]
    assert 3 <= len(sentences) <= 6


@pytest.mark.parametrize(("sigma", "meets"), [(0.015, True), (0.06, False)])
def test_conclusion_checks_the_rtk_bound(sigma: float, meets: bool) -> None:
    data, sentences = _sentences(sigmas={"ekf_gps": sigma})
    rmse = _ate(data.evaluations["truth"]["posyaw"]["ekf_gps"]).rmse
    assert (rmse <= RTK_LEVEL_BOUND_M) is meets
    verdict = "meets" if meets else "does not meet"
    assert sentences[1].startswith("Of the filters that fuse GNSS, against the RTK-level bound")
    assert f"ekf_gps {verdict} it ({rmse:.3g} m)" in sentences[1]
    fused = _ate(data.evaluations["truth"]["posyaw"]["ekf_fused"]).rmse
    assert (
        f"ekf_fused {'meets' if fused <= RTK_LEVEL_BOUND_M else 'does not meet'} it"
        in (sentences[1])
    )


def test_conclusion_reports_the_vo_drift_in_percent() -> None:
    _, sentences = _sentences()
    drift = sentences[2]
    found = re.findall(r"(\d+\.\d) % (?:of the distance travelled )?over (\S+) m", drift)
    assert [length for _, length in found] == ["1.5", "0.5", "1"]
    for pct, _ in found:  # the VO over-estimates distance by exactly 3 %
        assert float(pct) == pytest.approx(100.0 * VO_SCALE_ERROR, abs=0.15)


def test_missing_parts_render_and_say_they_are_absent(tmp_path: Path) -> None:
    data = synthetic_experiment(truth=False, gnss=False, vo=False, thesis_tables=False)
    index = write_experiment_report(tmp_path, data)
    page = read_page(index)
    assert {"no-truth", "no-gnss", "no-vo", "no-counts"} <= page.ids
    for src in page.images:
        png_size(tmp_path / unquote(src))
    # raw trajectories, then aligned + statistics + ATE over time for the two LiDAR references
    assert len(page.images) == 1 + 3 * 2
    assert not any(r.group in ("vs_truth", "thesis") for r in page.rows)
    assert not any(r.attrs.get("data-estimate") in ("ekf_gps", "gnss", "vo") for r in page.rows)
    fused = page.row("table2", "vs_lidar", estimate="ekf_fused")
    expected = _ate(data.evaluations["lidar_lsq"]["posyaw"]["ekf_fused"])
    assert fused.cells[2:8] == _stats_cells(expected)
    text = " ".join(page.conclusion.split())
    assert "ekf_fused is the only filter evaluated" in text
    assert "this run has no true pose" in text
    assert "No filter that fuses GNSS ran in this run" in text
    assert "There is no visual odometry" in text
    assert "Without a true pose, the accuracy of the LiDAR reference itself is not measured" in text
    assert "thesis" not in text


def test_thesis_comparison_without_vo_names_the_gps_filter_only() -> None:
    data, sentences = _sentences(vo=False)
    rmse = _ate(data.evaluations["lidar_thesis"]["posyaw"]["ekf_gps"]).rmse
    last = sentences[-1]
    assert last.startswith("Against the LiDAR reference (the thesis' method), ekf_gps reaches")
    assert f"{rmse:.3g} m" in last and "1.41 m" in last and "ekf_vo" not in last
    assert f"{1.411699 / rmse:.2g} times smaller" in last


def test_re_length_missing_for_one_estimate_is_explained(tmp_path: Path) -> None:
    """An estimate too short for 1.5 m sub-trajectories gets its evaluation's note instead."""
    data = synthetic_experiment(gnss=False, vo=False, truth=False)
    short = Trajectory(
        data.estimates["wheel"].stamps_s[:20],
        data.estimates["wheel"].positions_xyz[:20],
        data.estimates["wheel"].quats_xyzw[:20],
        name="wheel",
    )
    options = EvaluationOptions(align=AlignMethod.POSYAW, rpe_deltas=())
    ev = evaluate(data.references["lidar_lsq"], short, options)
    assert "1.5" not in ev.re and ev.notes
    evaluations = {
        "lidar_lsq": {"posyaw": {**data.evaluations["lidar_lsq"]["posyaw"], "wheel": ev}}
    }
    record = ExperimentReportData(
        title="short wheel",
        description="",
        landmarks_xy=np.zeros((0, 2)),
        references={"lidar_lsq": data.references["lidar_lsq"]},
        estimates={"wheel": short},
        evaluations=evaluations,
        primary_alignment="posyaw",
        vo_inliers=Series(np.zeros(0), np.zeros(0)),
    )
    page = read_page(write_experiment_report(tmp_path, record))
    row = page.row("table3-1.5", "vs_lidar", estimate="wheel")
    assert row.cells[1].startswith("RE length 1.5 m")
    assert {"no-alignments", "no-truth", "no-vo", "no-gnss"} <= page.ids


def test_fix_state_shares_of_a_known_series() -> None:
    """Fixed 0–8 s, float 8–11 s, single 11–13 s, fixed 13–15 s, silence, fixed 18–22.4 s."""
    shares = fix_state_fractions(_gnss_series())
    # Every fix holds 0.2 s, but the last before the silence holds the 1 s limit (5 intervals):
    # 0–15.8 s with fixes, 15.8–18 s silent, 18–22.6 s with fixes.
    total = 15.8 + 2.2 + 4.6
    assert list(shares) == ["RTK fixed", "RTK float", "single", "no message"]
    assert shares["RTK float"] == pytest.approx(3.0 / total)
    assert shares["single"] == pytest.approx(2.0 / total)
    assert shares["no message"] == pytest.approx(2.2 / total)
    assert sum(shares.values()) == pytest.approx(1.0)


def test_page_order_of_estimates_is_fixed() -> None:
    names = ["zeta", "gnss", "lidar_thesis", "vo", "ekf_fused", "lidar_lsq", "wheel", "ekf_gps"]
    assert ordered_estimates(names) == [
        "ekf_gps",
        "ekf_fused",
        "wheel",
        "vo",
        "gnss",
        "lidar_lsq",
        "lidar_thesis",
        "zeta",
    ]


def _jump_to_first_fix(traj: Trajectory, fix_s: float, name: str) -> Trajectory:
    """``traj`` held at (0, 0) until ``fix_s`` (a GNSS filter before its first fix), then
    pulled onto it over 0.5 s."""
    s = traj.stamps_s - fix_s
    weight = np.clip(s / 0.5, 0.0, 1.0)[:, None]
    return Trajectory(traj.stamps_s, weight * traj.positions_xyz, traj.quats_xyzw, name=name)


def dual_ekf_without_truth(
    *, jump: bool = True, reference: str = "rtk_gnss"
) -> ExperimentReportData:
    """A user's robot: the RTK fixes (from the first fix on) or a reference file (the whole
    run) as the reference, no LiDAR, no landmarks, no truth; ekf_local (wheels + IMU) and
    ekf_global (+ GNSS, which starts at the origin 3 s before the first fix when ``jump``)."""
    rng = np.random.default_rng(7)
    truth = transformed(thesis_drive(), geometry.yaw_rotation(0.0), np.array([4.0, 2.0, 0.0]))
    fix_s = T0_S + 3.0
    assert truth.stamps_s is not None
    rtk = noisy(truth.select(np.flatnonzero(truth.stamps_s >= fix_s)), rng, 0.01, 0.0, "rtk_gnss")
    ref = rtk if reference == "rtk_gnss" else noisy(truth, rng, 0.01, 0.0, name=reference)
    local = _odom_frame(noisy(truth, rng, 0.02, 0.001, name="ekf_local"), "ekf_local")
    smooth = noisy(truth, rng, 0.01, 0.001, name="ekf_global")
    ekf_global = _jump_to_first_fix(smooth, fix_s, "ekf_global") if jump else smooth
    references = {reference: ref}
    estimates = {"ekf_local": local, "ekf_global": ekf_global}
    options = EvaluationOptions(align=AlignMethod.POSYAW, t_max_diff=0.02, rpe_deltas=())
    evaluations = {
        reference: {"posyaw": {n: evaluate(ref, t, options) for n, t in estimates.items()}}
    }
    return ExperimentReportData(
        title="vinenav experiment: my_robot",
        description="Experiment 'my_robot' on the recording my_robot.bag.",
        landmarks_xy=np.zeros((0, 2)),
        references=references,
        estimates=estimates,
        evaluations=evaluations,
        primary_alignment="posyaw",
        gnss_fix_quality=Series(rtk.stamps_s, np.full(len(rtk), 4.0)),
        thesis_tables=False,
        reference="rtk_gnss" if reference == "rtk_gnss" else "file",
        reference_name=reference,
        reference_file=None if reference == "rtk_gnss" else Path(f"/data/{reference}.tum"),
        gnss_filters=("ekf_global",),
        gnss_first_fix_s=fix_s,
        t_max_diff_s=0.02,
    )


def test_dual_ekf_run_without_truth_or_lidar_says_only_what_it_had(tmp_path: Path) -> None:
    """No sentence may speak of a LiDAR reference, landmarks or a missing GPS filter when the
    run had no LiDAR, no landmarks and an ekf_global fusing GNSS; the reference is named."""
    data = dual_ekf_without_truth(jump=False)
    page = read_page(write_experiment_report(tmp_path, data))
    text = " ".join(" ".join(page.text).split())
    assert "LiDAR" not in text and "landmark" not in text and "ekf_gps" not in text
    assert "the thesis'" not in text and "Figs. 57" not in text  # not the thesis replica
    assert (
        "This run has no true pose (truth): the estimates are compared with the RTK-fixed GNSS "
        "fixes." in text
    )
    assert "n = poses paired by nearest stamp within t_max_diff_s = 0.02 s" in text
    assert "References (wide lines; rtk_gnss dashed) and estimates" in text
    conclusion = " ".join(page.conclusion.split())
    rmse = _ate(data.evaluations["rtk_gnss"]["posyaw"]["ekf_global"]).rmse
    verdict = "meets" if rmse <= RTK_LEVEL_BOUND_M else "does not meet"
    assert f"The filter that fuses GNSS, ekf_global, {verdict} the RTK-level bound" in conclusion
    assert f"{rmse:.3g} m" in conclusion
    assert "gnss-start" not in page.ids  # a filter that starts on its fixes gets no note


@pytest.mark.parametrize("reference", ["rtk_gnss", "mocap_run"])
def test_a_gnss_filter_whose_error_is_its_start_gets_a_note(tmp_path: Path, reference) -> None:
    data = dual_ekf_without_truth(jump=True, reference=reference)
    ev = data.evaluations[reference]["posyaw"]["ekf_global"]
    stamps, errors = ev.ref.stamps_s, ev.ate.trans_m
    assert stamps is not None
    start = stamps < (data.gnss_first_fix_s or 0.0) + 2.0
    share = np.sum(errors[start] ** 2) / np.sum(errors**2)
    assert share > 0.5  # the data are what the case says
    page = read_page(write_experiment_report(tmp_path, data))
    assert "gnss-start" in page.ids
    text = " ".join(" ".join(page.text).split())
    rmse = lambda e: float(np.sqrt(np.mean(e**2)))  # noqa: E731
    against = "the RTK-fixed GNSS fixes" if reference == "rtk_gnss" else "the reference mocap_run"
    assert (
        f"ekf_global against {against}: {100 * share:.0f} % of its squared ATE "
        f"comes from its start, the {int(start.sum())} poses up to 2 s after the first GNSS fix"
    ) in text
    before = stamps < (data.gnss_first_fix_s or 0.0)
    if reference == "rtk_gnss":  # the RTK fixes begin with the first fix
        assert not before.any() and "no pose before the fix" in text
    else:  # the file covers the 3 s at the origin; the page names it
        assert "the estimates are compared with the reference file /data/mocap_run.tum." in text
        assert "the trajectory file given with --reference: /data/mocap_run.tum." in text
        assert (
            page.conclusion.split("Conclusion", 1)[1]
            .strip()
            .startswith("ekf_local is the most accurate filter against the reference mocap_run")
        )
        assert before.sum() == 60
        assert f"60 poses before the fix (ATE RMSE {rmse(errors[before]):.3g} m)" in text
    assert f"ATE RMSE {rmse(errors[start]):.3g} m (max {np.max(errors[start]):.3g} m)" in text
    assert f"{rmse(errors[~start]):.3g} m over the {int((~start).sum())} poses after it" in text
    assert "ekf_local against" not in text  # fuses no GNSS
    # The scores are unchanged: Table 2 still holds the full ATE.
    row = page.row("table2", reference_key(reference), estimate="ekf_global")
    assert row.cells[2] == f"{rmse(errors):.6f}"
