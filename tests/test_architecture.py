"""The import rules of ARCHITECTURE.md, enforced on the source tree."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "vinenav"

ALL = {p.stem for p in SRC.iterdir() if p.suffix == ".py" or (p / "__init__.py").exists()} - {
    "__init__",
    "__main__",
}
# package -> vinenav sub-packages it must never import
FORBIDDEN = {
    "evaluation": {"sim", "fusion", "io", "odometry", "groundtruth", "pipeline", "report", "cli"},
    "fusion": {"io", "sim", "odometry", "pipeline", "report", "cli"},
    "sim": {"odometry", "fusion", "groundtruth", "evaluation", "pipeline", "report", "cli"},
    "io": {"evaluation", "fusion", "sim", "odometry", "groundtruth", "pipeline", "report", "cli"},
    "report": {"io", "pipeline", "cli", "sim", "fusion"},
    "types": {"io", "evaluation", "fusion", "sim", "pipeline", "report", "cli"},
    "geometry": {"io", "evaluation", "fusion", "sim", "pipeline", "report", "cli", "types"},
    "odometry": {"sim", "fusion", "groundtruth", "evaluation", "pipeline", "report", "commands",
                 "cli"},
    "groundtruth": {"io", "sim", "fusion", "odometry", "evaluation", "pipeline", "report",
                    "commands", "cli"},
    "pipeline": {"commands", "cli"},
    "commands": {"sim", "fusion", "groundtruth", "evaluation", "report", "cli"},
    "cli": {"io", "sim", "fusion", "odometry", "groundtruth", "report"},
    "stream": {"io", "sim", "odometry", "groundtruth", "evaluation", "pipeline", "report",
               "commands", "cli", "ros1"},
    "ros1": {"io", "sim", "odometry", "groundtruth", "evaluation", "pipeline", "report",
             "commands", "cli"},
    # the robot_localization parameter model, shared by io and fusion: errors and types at most
    "filter_params": ALL - {"errors", "types", "geometry"},
    "output_files": ALL - {"errors"},
    "interrupts": ALL,
    "recording": ALL,  # the recording contract is names only
    "names": ALL,
}  # fmt: skip
for _package, _forbidden in FORBIDDEN.items():
    if _package not in (
        "commands",
        "ros1",
        "interrupts",
        "output_files",
        "recording",
        "names",
        "filter_params",
    ):
        _forbidden.add("ros1")  # only the node command imports the ROS adapter

ROS1_PACKAGES = {
    "rospy", "rosgraph", "roslib", "genpy", "tf2_ros", "tf2_msgs", "nav_msgs", "sensor_msgs",
    "geometry_msgs", "std_msgs", "diagnostic_msgs", "rosgraph_msgs",
}  # fmt: skip


ALLOWED_MODULES = {
    "ros1": {
        "vinenav.io.rosbag.images",
        "vinenav.io.rosbag.fields",
        "vinenav.io.rosbag.builder",
        "vinenav.io.rosbag.msgtypes",
        "vinenav.io.rosbag.time",
    }
}
"""Modules of a forbidden sub-package a package may still import: the pixel codec of
``sensor_msgs/Image`` and the message-field readers (numpy only) read a bag's messages and a live
ROS 1 node's alike."""


def imported_subpackages(path: Path, allowed: set[str] | frozenset[str] = frozenset()) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            if name in allowed:
                continue
            parts = name.split(".")
            if parts[0] == "vinenav" and len(parts) > 1:
                found.add(parts[1])
    return found


def modules_of(package: str) -> list[Path]:
    single = SRC / f"{package}.py"
    return [single] if single.exists() else sorted((SRC / package).rglob("*.py"))


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_respects_import_rules(package: str):
    for module in modules_of(package):
        allowed = ALLOWED_MODULES.get(package, set())
        bad = imported_subpackages(module, allowed) & FORBIDDEN[package]
        assert not bad, f"{module.relative_to(SRC)} imports vinenav.{sorted(bad)}"


def test_no_module_imports_evo():
    for module in SRC.rglob("*.py"):
        tree = ast.parse(module.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                assert all(a.name.split(".")[0] != "evo" for a in node.names), module
            if isinstance(node, ast.ImportFrom) and node.module:
                assert node.module.split(".")[0] != "evo", module


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the vinenav modules it imports anywhere (functions and TYPE_CHECKING blocks
    included). ``from package import submodule`` is an edge to the submodule."""
    modules = {module_name(p): p for p in SRC.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                deps |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                subs = {f"{node.module}.{a.name}" for a in node.names} & set(modules)
                deps |= subs or {node.module}
        graph[name] = {d for d in deps if d in modules and d != name}
    return graph


def test_no_import_cycles():
    graph = import_graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(module: str) -> None:
        state[module] = 1
        path.append(module)
        for dep in sorted(graph[module]):
            if state.get(dep) == 1:
                cycle = [*path[path.index(dep) :], dep]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if dep not in state:
                visit(dep)
        path.pop()
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module)


def test_no_relative_imports():
    for module in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(module.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                assert node.level == 0, f"{module.relative_to(SRC)}: relative import"


def top_level_imports(path: Path, everywhere: bool = True) -> set[str]:
    """First components of the modules ``path`` imports (anywhere, or only at module level)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    nodes = ast.walk(tree) if everywhere else iter(tree.body)
    found: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module.split(".")[0])
    return found


ROSPY_MODULES = {"ros1/node.py", "ros1/live.py"}
"""The ROS 1 adapter's modules that run a rospy node: ``vinenav node`` and ``simulate --live``."""
ROS1_COMMANDS = {"commands/node.py", "commands/simulate.py"}
"""The commands that import the ROS 1 adapter (inside the command, only when it runs on ROS)."""


def test_only_the_ros_adapter_imports_ros():
    """rospy in the node modules of vinenav/ros1/ only; ROS message packages in vinenav/ros1/."""
    for module in SRC.rglob("*.py"):
        ros = top_level_imports(module) & ROS1_PACKAGES
        where = module.relative_to(SRC).as_posix()
        if where in ROSPY_MODULES:
            continue
        if where.startswith("ros1/"):
            assert "rospy" not in ros, f"{where} imports rospy"
        else:
            assert not ros, f"{where} imports {sorted(ros)}"


def test_only_the_ros_commands_import_the_adapter_and_only_when_they_run():
    for module in SRC.rglob("*.py"):
        where = module.relative_to(SRC).as_posix()
        if where.startswith("ros1/"):
            continue
        uses = "ros1" in imported_subpackages(module)
        assert not uses or where in ROS1_COMMANDS, f"{where} imports vinenav.ros1"
    for where in ROS1_COMMANDS:
        tree = ast.parse((SRC / where).read_text(encoding="utf-8"))
        module_level = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)]
        assert all("ros1" not in (getattr(n, "module", "") or "") for n in module_level), where
