"""vinenav's numbers against evo's, with evo run as a separate program (it is GPL-3.0).

Every alignment both tools share (SE(3), Sim(3), scale, origin, none, first-N) and every RPE pair
selection (frames, metres, radians, degrees; consecutive and all pairs; pairs on the reference) is
compared on real and synthetic trajectories with noise, gaps and time offsets, to 1e-9 relative.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

from tests.synthetic import noisy, random_rotation, smooth_trajectory, transformed, write_tum_plain
from vinenav.evaluation.alignment import AlignMethod
from vinenav.evaluation.evaluate import EvaluationOptions
from vinenav.evaluation.pairs import DeltaUnit
from vinenav.pipeline.evaluate import EvaluateRequest, run_evaluate

STAT_KEYS = ("rmse", "mean", "median", "std", "min", "max", "sse")
EVO_ALIGN_FLAGS = {
    AlignMethod.SE3: ["-a"],
    AlignMethod.SIM3: ["-a", "-s"],
    AlignMethod.SCALE: ["-s"],
    AlignMethod.ORIGIN: ["--align_origin"],
    AlignMethod.NONE: [],
}
EVO_UNIT = {
    DeltaUnit.FRAMES: "f",
    DeltaUnit.METRES: "m",
    DeltaUnit.RADIANS: "r",
    DeltaUnit.DEGREES: "d",
}


def evo_program(name: str) -> str:
    """The evo executable installed beside this interpreter (from the test extra of the lock)."""
    beside = Path(sys.executable).parent / name
    found = str(beside) if beside.exists() else shutil.which(name)
    if found is None:
        pytest.fail(f"{name} is not installed: it is part of requirements.lock (test extra)")
    return found


def run_evo(args: list[str], tmp_path: Path) -> tuple[dict[str, float], int]:
    """Run one evo program, return its statistics and the number of errors it measured."""
    out = tmp_path / f"evo_{len(list(tmp_path.glob('evo_*.zip')))}.zip"
    cmd = [evo_program(args[0]), *args[1:], "--no_warnings", "--silent", "--save_results", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout}\n{proc.stderr}"
    with zipfile.ZipFile(out) as archive:
        stats = json.loads(archive.read("stats.json"))
        with archive.open("error_array.npy") as handle:
            n = int(np.load(handle).size)
    return stats, n


def assert_same(ours: dict[str, float], theirs: dict[str, float], n_theirs: int, what: str) -> None:
    assert ours["n"] == n_theirs, f"{what}: {ours['n']} errors here, {n_theirs} in evo"
    for key in STAT_KEYS:
        assert ours[key] == pytest.approx(theirs[key], rel=1e-9, abs=1e-13), (
            f"{what}: {key} = {ours[key]!r} here, {theirs[key]!r} in evo"
        )


@dataclass(frozen=True)
class Case:
    ref: Path
    est: Path
    fmt: str


@pytest.fixture(scope="module")
def synthetic_case(tmp_path_factory: pytest.TempPathFactory) -> Case:
    """100 Hz truth; an estimate at ~33 Hz with stamp jitter, a 0.25 s clock offset, two gaps,
    position/rotation noise, a random rigid transform and a scale of 1.3."""
    rng = np.random.default_rng(7)
    folder = tmp_path_factory.mktemp("synthetic")
    truth = smooth_trajectory(3000)
    keep = np.arange(0, 3000, 3)
    keep = keep[(keep < 900) | (keep > 1000)]
    keep = keep[(keep < 2000) | (keep > 2150)]
    est = noisy(truth.select(keep), rng, sigma_m=0.03, sigma_rad=0.01)
    est = transformed(est, random_rotation(rng), rng.normal(0, 5, 3), scale=1.3)
    jitter = rng.uniform(-0.002, 0.002, len(est))
    est = replace(est, stamps_s=est.stamps_s - 0.25 + jitter)
    write_tum_plain(truth, str(folder / "truth.txt"))
    write_tum_plain(est, str(folder / "estimate.txt"))
    return Case(folder / "truth.txt", folder / "estimate.txt", "tum")


@pytest.fixture(scope="module")
def dense_estimate_case(tmp_path_factory: pytest.TempPathFactory) -> Case:
    """The estimate denser than the reference (the other association branch), with an offset."""
    rng = np.random.default_rng(11)
    folder = tmp_path_factory.mktemp("dense")
    truth = smooth_trajectory(2000)
    ref = truth.select(np.arange(0, 2000, 4))
    est = noisy(truth, rng, sigma_m=0.01, sigma_rad=0.005)
    est = replace(est, stamps_s=est.stamps_s + 0.1)
    write_tum_plain(ref, str(folder / "sparse_ref.txt"))
    write_tum_plain(est, str(folder / "dense_est.txt"))
    return Case(folder / "sparse_ref.txt", folder / "dense_est.txt", "tum")


def ours(case: Case, options: EvaluationOptions) -> dict[str, object]:
    outcome = run_evaluate(EvaluateRequest(case.ref, [case.est], fmt=case.fmt, options=options))
    return next(iter(outcome.summary["estimates"].values()))


def evo_common(case: Case, options: EvaluationOptions) -> list[str]:
    args = [case.fmt, str(case.ref), str(case.est), *EVO_ALIGN_FLAGS[options.align]]
    if options.n_to_align is not None:
        args += ["--n_to_align", str(options.n_to_align)]
    if case.fmt == "tum":
        args += ["--t_max_diff", repr(options.t_max_diff), "--t_offset", repr(options.t_offset_s)]
    return args


ALIGNMENTS = [
    (AlignMethod.SE3, None),
    (AlignMethod.SIM3, None),
    (AlignMethod.SCALE, None),
    (AlignMethod.ORIGIN, None),
    (AlignMethod.NONE, None),
    (AlignMethod.SE3, 150),
    (AlignMethod.SIM3, 150),
]


@pytest.mark.parametrize(("align", "n_to_align"), ALIGNMENTS)
def test_ape_matches_evo_on_synthetic(synthetic_case: Case, tmp_path: Path, align, n_to_align):
    options = EvaluationOptions(
        align=align, n_to_align=n_to_align, t_offset_s=0.25, re_lengths_m=()
    )
    summary = ours(synthetic_case, options)
    base = ["evo_ape", *evo_common(synthetic_case, options)]
    assert_same(summary["ate"], *run_evo(base, tmp_path), f"APE {align.value}")
    rot = run_evo([*base, "-r", "angle_deg"], tmp_path)
    assert_same(summary["ate_rot_deg"], *rot, f"APE angle {align.value}")


RPE_CASES = [
    (1.0, DeltaUnit.FRAMES, False, False),
    (7.0, DeltaUnit.FRAMES, True, False),
    (0.5, DeltaUnit.METRES, False, False),
    (2.0, DeltaUnit.METRES, False, True),
    (1.0, DeltaUnit.METRES, True, False),
    (0.3, DeltaUnit.RADIANS, False, False),
    (10.0, DeltaUnit.DEGREES, False, False),
    (20.0, DeltaUnit.DEGREES, True, False),
]


@pytest.mark.parametrize(("delta", "unit", "all_pairs", "from_ref"), RPE_CASES)
@pytest.mark.parametrize("align", [AlignMethod.SE3, AlignMethod.SIM3])
def test_rpe_matches_evo_on_synthetic(
    synthetic_case: Case, tmp_path: Path, align, delta, unit, all_pairs, from_ref
):
    options = EvaluationOptions(
        align=align,
        t_offset_s=0.25,
        rpe_deltas=(delta,),
        rpe_unit=unit,
        all_pairs=all_pairs,
        pairs_from_reference=from_ref,
        re_lengths_m=(),
    )
    summary = ours(synthetic_case, options)
    args = [
        "evo_rpe",
        *evo_common(synthetic_case, options),
        "-d",
        repr(delta),
        "-u",
        EVO_UNIT[unit],
    ]
    args += ["--all_pairs"] * all_pairs + ["--pairs_from_reference"] * from_ref
    key = f"{delta:g}"
    what = f"RPE {delta} {unit.value} all_pairs={all_pairs} from_ref={from_ref} {align.value}"
    assert_same(summary["rpe"][key], *run_evo(args, tmp_path), what)
    rot = run_evo([*args, "-r", "angle_deg"], tmp_path)
    assert_same(summary["rpe_rot_deg"][key], *rot, what + " angle")


@pytest.mark.parametrize("align", [AlignMethod.SE3, AlignMethod.SIM3, AlignMethod.NONE])
def test_dense_estimate_branch_matches_evo(dense_estimate_case: Case, tmp_path: Path, align):
    options = EvaluationOptions(
        align=align, t_offset_s=-0.1, rpe_deltas=(1.0,), rpe_unit=DeltaUnit.METRES, re_lengths_m=()
    )
    summary = ours(dense_estimate_case, options)
    common = evo_common(dense_estimate_case, options)
    assert_same(summary["ate"], *run_evo(["evo_ape", *common], tmp_path), "APE dense")
    rpe = run_evo(["evo_rpe", *common, "-d", "1.0", "-u", "m"], tmp_path)
    assert_same(summary["rpe"]["1"], *rpe, "RPE dense")


@pytest.mark.parametrize("align", [AlignMethod.SE3, AlignMethod.SIM3, AlignMethod.ORIGIN])
def test_real_tum_matches_evo(shared_data: Path, tmp_path: Path, align):
    folder = shared_data / "evo"
    case = Case(
        folder / "freiburg1_xyz-groundtruth.txt", folder / "freiburg1_xyz-rgbdslam.txt", "tum"
    )
    options = EvaluationOptions(
        align=align, rpe_deltas=(0.25,), rpe_unit=DeltaUnit.METRES, re_lengths_m=()
    )
    summary = ours(case, options)
    common = evo_common(case, options)
    assert_same(summary["ate"], *run_evo(["evo_ape", *common], tmp_path), "APE fr1_xyz")
    rpe = run_evo(["evo_rpe", *common, "-d", "0.25", "-u", "m"], tmp_path)
    assert_same(summary["rpe"]["0.25"], *rpe, "RPE fr1_xyz")


KITTI_RPE_REL = 1e-4
"""The README's bound for RPE on KITTI files (measured on KITTI 00: at most 5.0e-5)."""


@pytest.mark.parametrize("align", [AlignMethod.SE3, AlignMethod.SIM3])
@pytest.mark.parametrize("delta", [1, 10, 100])
def test_real_kitti_matches_evo(shared_data: Path, tmp_path: Path, align, delta):
    folder = shared_data / "evo"
    case = Case(folder / "KITTI_00_gt.txt", folder / "KITTI_00_ORB.txt", "kitti")
    options = EvaluationOptions(
        align=align, rpe_deltas=(float(delta),), rpe_unit=DeltaUnit.FRAMES, re_lengths_m=()
    )
    summary = ours(case, options)
    common = evo_common(case, options)
    assert_same(summary["ate"], *run_evo(["evo_ape", *common], tmp_path), f"APE KITTI {align}")
    # KITTI files print rotations with 9 digits, so their matrices are not quite orthonormal
    # (entries like 0.999999940). evo keeps them as they are and inverts them by transposing;
    # vinenav projects each onto SO(3) when reading, so that every orientation is a rotation.
    # The APE is unaffected (1e-9); relative poses move by up to ~1e-6 m, which is 5e-5 of the
    # smallest 1-frame errors. The README states this bound.
    theirs, n = run_evo(["evo_rpe", *common, "-d", str(delta), "-u", "f"], tmp_path)
    ours_rpe = summary["rpe"][str(delta)]
    assert ours_rpe["n"] == n
    for key in STAT_KEYS:
        assert ours_rpe[key] == pytest.approx(theirs[key], rel=KITTI_RPE_REL), key


@pytest.fixture(scope="module")
def repeated_stamps_case(tmp_path_factory: pytest.TempPathFactory) -> Case:
    """TUM files with repeated stamps, as 4-decimal stamps at 100 Hz make them: the reference
    repeats four stamps (one three times), the estimate two."""
    rng = np.random.default_rng(23)
    folder = tmp_path_factory.mktemp("repeated")
    truth = smooth_trajectory(1500)
    stamps = truth.stamps_s.copy()
    for i in (100, 101, 640, 1210):
        stamps[i] = stamps[i - 1]
    ref = replace(truth, stamps_s=stamps)
    est = noisy(truth.select(np.arange(0, 1500, 2)), rng, sigma_m=0.02, sigma_rad=0.01)
    est_stamps = est.stamps_s + rng.uniform(-0.003, 0.003, len(est))
    est_stamps.sort()
    est_stamps[[300, 500]] = est_stamps[[299, 499]]
    est = replace(est, stamps_s=est_stamps)
    write_tum_plain(ref, str(folder / "truth_repeats.txt"))
    write_tum_plain(est, str(folder / "estimate_repeats.txt"))
    return Case(folder / "truth_repeats.txt", folder / "estimate_repeats.txt", "tum")


@pytest.mark.parametrize("swap", [False, True], ids=["dense_ref", "dense_est"])
@pytest.mark.parametrize("align", [AlignMethod.SE3, AlignMethod.SIM3, AlignMethod.NONE])
def test_repeated_stamps_match_evo(repeated_stamps_case: Case, tmp_path: Path, align, swap):
    case = repeated_stamps_case
    if swap:  # the other association branch: the repeats are then in the walked trajectory
        case = Case(case.est, case.ref, case.fmt)
    options = EvaluationOptions(
        align=align, rpe_deltas=(0.5,), rpe_unit=DeltaUnit.METRES, re_lengths_m=()
    )
    outcome = run_evaluate(EvaluateRequest(case.ref, [case.est], fmt="tum", options=options))
    counts = [w.split(": ", 1)[1].split(",")[0] for w in outcome.warnings]
    expected = ["4 repeated stamp(s)", "2 repeated stamp(s)"]  # the reader's one line per file
    assert counts == (expected[::-1] if swap else expected)
    summary = next(iter(outcome.summary["estimates"].values()))
    common = evo_common(case, options)
    assert_same(summary["ate"], *run_evo(["evo_ape", *common], tmp_path), "APE repeats")
    rpe = run_evo(["evo_rpe", *common, "-d", "0.5", "-u", "m"], tmp_path)
    assert_same(summary["rpe"]["0.5"], *rpe, "RPE repeats")
