"""``vinenav evaluate`` as a user runs it: a separate process, real files, exit codes."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.synthetic import smooth_trajectory, write_tum_plain

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "tum_freiburg1_xyz"
GT = EXAMPLES / "freiburg1_xyz-groundtruth.txt"
EST = EXAMPLES / "freiburg1_xyz-rgbdslam.txt"


def vinenav(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vinenav", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def test_help_explains_the_options():
    proc = vinenav("evaluate", "--help")
    assert proc.returncode == 0
    for flag in ("--align", "--delta", "--delta-unit", "--t-max-diff", "--re-lengths", "--json"):
        assert flag in proc.stdout


def test_demo_equivalent_run_writes_json_csv_figures_and_report(tmp_path: Path):
    out = tmp_path / "report"
    proc = vinenav(
        "evaluate",
        GT,
        EST,
        "--align",
        "se3",
        "--delta",
        "0.5",
        "1",
        "--delta-unit",
        "m",
        "--out",
        out,
        "--json",
        out / "summary.json",
    )
    assert proc.returncode == 0, proc.stderr
    assert "index.html" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    stats = summary["estimates"]["freiburg1_xyz-rgbdslam"]
    assert stats["ate"]["rmse"] == pytest.approx(0.013470088849733695, rel=1e-9)
    assert stats["rpe"]["0.5"]["rmse"] == pytest.approx(0.02408216318478095, rel=1e-9)
    assert set(stats["rpe"]) == {"0.5", "1"}
    assert set(stats["re"]) == {"0.5", "1", "1.5"}
    assert stats["n"] == 785
    # The per-pose CSV holds the errors the statistics were computed from.
    rows = np.loadtxt(out / "freiburg1_xyz-rgbdslam_ate.csv", delimiter=",", skiprows=1)
    assert rows.shape == (785, 4)
    assert np.sqrt(np.mean(rows[:, 2] ** 2)) == pytest.approx(stats["ate"]["rmse"], rel=1e-9)
    assert np.all(np.diff(rows[:, 1]) >= 0.0)  # distance along the path
    names = {p.name for p in out.iterdir()}
    assert {f"freiburg1_xyz-rgbdslam_rpe_{d}.csv" for d in ("0.5", "1")} <= names
    assert {f"freiburg1_xyz-rgbdslam_re_{k}m.csv" for k in ("0.5", "1", "1.5")} <= names
    # Every figure the page shows is a PNG in the folder, and the page prints the ATE.
    html = (out / "index.html").read_text()
    shown = set(re.findall(r'src="([^"]+\.png)"', html))
    assert shown and shown <= names
    for png in shown:
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"{stats['ate']['rmse']:.4f}" in html or f"{stats['ate']['rmse']:.6f}" in html


def test_estimates_with_the_same_stem_get_distinct_names_and_none_is_dropped(tmp_path: Path):
    ests = [tmp_path / "a" / "est.txt", tmp_path / "b" / "est.txt", tmp_path / "c" / "est_2.txt"]
    for k, path in enumerate(ests):
        path.parent.mkdir()
        lines = EST.read_text().splitlines()
        path.write_text("\n".join(lines[: len(lines) - 50 * k]) + "\n")  # told apart by n
    out = tmp_path / "s.json"
    proc = vinenav("evaluate", GT, *ests, "--no-re", "--json", out)
    assert proc.returncode == 0, proc.stderr
    estimates = json.loads(out.read_text())["estimates"]
    assert list(estimates) == ["est", "est_3", "est_2"]
    counts = [estimates[name]["n"] for name in ("est", "est_3", "est_2")]
    assert counts[0] > counts[1] > counts[2]  # each name holds its own file's evaluation


def bad_file(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD_LINE = "1.0 0 0 0 0 0 0 1\n"
BAD_INPUTS = {
    "empty": ("", "no poses"),
    "columns": ("# t x y z qx qy qz qw\n1.0 0 0 0 0 0 1\n", "8"),
    "non_numeric": (GOOD_LINE + "2.0 0 abc 0 0 0 0 1\n", "ty"),
    "nan": (GOOD_LINE + "2.0 0 0 nan 0 0 0 1\n", "tz"),
    "unsorted": (GOOD_LINE + "3.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 1\n", "line 3|:3"),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_estimate_file_is_one_clear_line_and_exit_2(tmp_path: Path, case: str):
    text, expected = BAD_INPUTS[case]
    path = bad_file(tmp_path, f"{case}.txt", text)
    proc = vinenav("evaluate", GT, path, "--format", "tum", "--json", tmp_path / "s.json")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert path.name in lines[0]
    assert any(part in lines[0] for part in expected.split("|")), lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # nothing written


def test_no_time_overlap_and_too_few_poses(tmp_path: Path):
    ref = smooth_trajectory(300)
    write_tum_plain(ref, str(tmp_path / "ref.txt"))
    late = type(ref)(ref.stamps_s + 1e5, ref.positions_xyz, ref.quats_xyzw)
    write_tum_plain(late, str(tmp_path / "late.txt"))
    proc = vinenav("evaluate", tmp_path / "ref.txt", tmp_path / "late.txt")
    assert proc.returncode == 2
    assert "overlap" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    two = ref.select(np.array([10, 20]))
    write_tum_plain(two, str(tmp_path / "two.txt"))
    proc = vinenav("evaluate", tmp_path / "ref.txt", tmp_path / "two.txt")
    assert proc.returncode == 2
    assert "at least 3" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_missing_file_is_a_clear_error(tmp_path: Path):
    proc = vinenav("evaluate", GT, tmp_path / "nope.txt", "--format", "tum")
    assert proc.returncode == 2
    assert "nope.txt" in proc.stderr and "Traceback" not in proc.stderr


def test_evaluate_imports_only_what_it_needs(tmp_path: Path):
    """Start-up time: ``vinenav evaluate`` (JSON, no report, not on a terminal) loads neither the
    other commands' dependencies nor the report's, nor rich's live display."""
    script = (
        "import sys\n"
        "from vinenav.cli import main\n"
        "try:\n"
        "    main(sys.argv[1:])\n"
        "except SystemExit as exc:\n"
        "    assert not exc.code, exc.code\n"
        "print('MODULES', *sorted(sys.modules))\n"
    )
    args = ["evaluate", GT, EST, "--no-re", "--json", tmp_path / "s.json"]
    proc = subprocess.run(
        [sys.executable, "-c", script, *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    line = next(x for x in proc.stdout.splitlines() if x.startswith("MODULES "))
    loaded = {name.split(".")[0] for name in line.split()[1:]} | set(line.split()[1:])
    heavy = {
        "yaml",
        "scipy",
        "matplotlib",
        "pymap3d",
        "rosbags",
        "cv2",
        "rich.progress",
        "rich.status",
        "rich.live",
        "vinenav.report",
        "vinenav.fusion",
        "vinenav.sim",
    }
    assert not heavy & loaded, f"vinenav evaluate imports {sorted(heavy & loaded)}"


def test_a_reader_that_stops_early_costs_no_output(tmp_path: Path):
    """``vinenav ... | head -1``: the pipe closes after one line; the command still finishes
    its work and its files, exits 0, and prints no error about the pipe."""
    data = Path(__file__).parent / "data" / "robot_localization"
    tum = tmp_path / "fused.tum"
    params = data / "test_ekf_localization_node_bag2.yaml"
    command = [str(Path(sys.executable).parent / "vinenav"), "fuse", str(data / "test2.bag"),
               "--params", str(params), "--tum", str(tum)]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline()
    proc.stdout.close()  # as `head -1` does
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert "Broken pipe" not in stderr and "Traceback" not in stderr
    assert len(tum.read_text().splitlines()) > 3000  # every state of test2.bag (3049)


@pytest.mark.parametrize(
    "words", [["--delta", "0"], ["--delta", "-1"], ["--delta", "0.5", "0"], ["--re-lengths", "0"]]
)
def test_a_delta_or_length_that_is_not_positive_is_a_usage_error(words: list[str]):
    proc = vinenav("evaluate", GT, EST, *words)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "Invalid value" in line]
    assert len(errors) == 1, proc.stderr
    assert f"Invalid value for '{words[0]}': expected positive numbers, got" in errors[0]
    assert proc.stdout == ""  # nothing was evaluated


def test_only_the_file_without_stamps_is_said_to_have_none(tmp_path: Path):
    kitti = tmp_path / "kitti.txt"
    kitti.write_text("1 0 0 0 0 1 0 0 0 0 1 0\n" * 5)
    proc = vinenav("evaluate", kitti, EST, "--no-re")
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert len(line.splitlines()) == 1
    assert "'kitti' has no stamps (unlike 'freiburg1_xyz-rgbdslam')" in line
    assert "(5 vs 788 poses)" in line


def test_a_window_with_no_pairs_names_the_nearest_gap():
    proc = vinenav("evaluate", GT, EST, "--t-max-diff", "0")
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert len(line.splitlines()) == 1
    assert "do not overlap" not in line
    gt = np.loadtxt(GT, usecols=0)
    est = np.loadtxt(EST, usecols=0)
    gap = np.min(np.abs(gt[:, None] - est[None, :]))
    assert (
        "no stamp pairs of 'freiburg1_xyz-rgbdslam'" in line and "within t_max_diff 0.0 s" in line
    )
    assert f"the nearest stamps are {gap:.6g} s apart" in line


def test_a_tum_file_read_as_euroc_names_the_comma_layout(tmp_path: Path):
    proc = vinenav("evaluate", GT, EST, "--format", "euroc")
    assert proc.returncode == 2
    line = proc.stderr.strip()
    assert "expected at least 8 comma-separated fields (timestamp,p_RS_R_x," in line
    assert "got 1 (8 blank-separated values: a TUM or KITTI file?)" in line


def test_non_unit_quaternions_are_said_once_per_file(tmp_path: Path):
    rows = np.loadtxt(EST)
    rows[10:13, 4:8] *= np.array([[1.01], [0.5], [1.0005]])  # lines 11-13: 2 off by > 1e-3
    path = tmp_path / "scaled.txt"
    np.savetxt(path, rows, fmt="%.9f")
    proc = vinenav("evaluate", GT, path, "--no-re")
    assert proc.returncode == 0, proc.stderr
    text = " ".join(proc.stdout.split())  # rich wraps long lines
    assert text.count("whose norm") == 1, proc.stdout
    assert "warning: " in text and "scaled.txt: 2 line(s) hold a quaternion whose norm" in text
    assert "is off 1 by more than 0.001, the worst 0.5 at line 12" in text
    clean = vinenav("evaluate", GT, EST, "--no-re")
    assert "whose norm" not in clean.stdout


def test_both_commands_help_names_the_association_windows():
    evaluate = " ".join(vinenav("evaluate", "--help").stdout.split())
    experiment = " ".join(vinenav("experiment", "--help").stdout.split())
    assert "default 0.01" in evaluate and "0.02 s" in evaluate
    assert "t_max_diff_s (0.02 s" in experiment and "evo's 0.01 s" in experiment


def test_fuse_resolves_relative_topics_and_takes_ros_remappings(tmp_path: Path):
    """robot_localization's own ``ekf.yaml`` reads ``example/odom`` (relative): vinenav fuse
    resolves it as a node in the root namespace does, names the sensor when the recording lacks
    it, and takes ``FROM:=TO`` words after the bag as a ROS node takes remappings."""
    data = Path(__file__).parent / "data" / "robot_localization"
    params = tmp_path / "ekf_example.yaml"
    params.write_text(
        "ekf_se:\n  frequency: 30\n  two_d_mode: true\n  odom0: example/odom\n"
        "  odom0_config: [false, false, false, false, false, false, true, true, false,\n"
        "                 false, false, true, false, false, false]\n"
    )
    missing = vinenav("fuse", data / "test2.bag", "--params", params)
    assert missing.returncode == 2, missing.stderr
    assert missing.stderr.strip().splitlines() == [
        f"vinenav: error: {params}: field 'odom0': /example/odom is not in the recording (its "
        "topics: /imu/data (sensor_msgs/msg/Imu), /jackal_velocity_controller/odom "
        "(nav_msgs/msg/Odometry)); remap it with /example/odom:=TOPIC after the bag, as for a "
        "ROS node"
    ]
    wheels = "/jackal_velocity_controller/odom"
    remapped = vinenav("fuse", data / "test2.bag", "--params", params,
                       f"example/odom:={wheels}", "--final-pose")  # fmt: skip
    assert remapped.returncode == 0, remapped.stderr
    direct = tmp_path / "direct.yaml"
    direct.write_text(params.read_text().replace("example/odom", wheels))
    same = vinenav("fuse", data / "test2.bag", "--params", direct, "--final-pose")
    final = [line for line in remapped.stdout.splitlines() if line.startswith("final_position")]
    assert final and final == [
        line for line in same.stdout.splitlines() if line.startswith("final_position")
    ]
    bad = vinenav("fuse", data / "test2.bag", "--params", params, "example/odom:=")
    assert bad.returncode == 2 and "expected FROM:=TO" in bad.stderr


@pytest.mark.parametrize(
    ("words", "message"),
    [
        (["evaluate", str(GT), str(EST), "--bogus"], "No such option: --bogus"),
        (["evaluate"], "Missing argument 'ref'"),
        (["fuse", str(GT), "--params"], "Option '--params' requires an argument"),
    ],
)
def test_a_bad_command_line_is_one_line_and_exit_2(words: list[str], message: str):
    done = vinenav(*words)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr
    assert lines[0].startswith("vinenav") and ": error: " in lines[0] and "--help" in lines[0]
