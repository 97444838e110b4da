"""Architecture and lint as tests (issue 9): the import contracts of pyproject.toml
([tool.importlinter]: pure cores import no ROS, control never imports the simulator, nodes and the
runtime never import the CLI, the runtime imports no node package), ruff over every package, and
control_nodes' declared dependencies (a controller box installs it with the runtime only)."""

import os
import re
import subprocess
import sys
from pathlib import Path

from conftest import REPO

BIN = Path(sys.executable).parent
PACKAGES = ["runtime", "sim_nodes", "control_nodes", "hmr", "tools", "bench", "tests"]


def run(*cmd: str) -> subprocess.CompletedProcess:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(str(REPO / d) for d in ("runtime", "sim_nodes", "control_nodes", ".")),
    }
    return subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)


def test_import_contracts_are_kept():
    r = run(str(BIN / "lint-imports"), "--no-cache")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "4 kept, 0 broken" in r.stdout


def test_ruff_finds_nothing():
    r = run(str(BIN / "ruff"), "check", "--no-cache", *PACKAGES)
    assert r.returncode == 0, r.stdout[-4000:]


def test_code_is_formatted():
    r = run(str(BIN / "ruff"), "format", "--check", "--no-cache", *PACKAGES)
    assert r.returncode == 0, r.stdout[-4000:]


def test_control_nodes_declare_no_simulator_or_cli_dependency():
    xml = (REPO / "control_nodes" / "package.xml").read_text()
    deps = set(re.findall(r"<(?:exec_|build_)?depend>([^<]+)</", xml))
    assert "hmr_runtime" in deps and "python3-filterpy" in deps
    assert not deps & {"sim_nodes", "hmr"}
    setup = (REPO / "control_nodes" / "setup.py").read_text()
    assert "sim_nodes" not in setup.replace("control_nodes", "")


def test_mypy_finds_nothing():
    """Types over the four packages ([tool.mypy] in pyproject.toml)."""
    r = run(str(BIN / "mypy"), "--no-incremental")
    assert r.returncode == 0, r.stdout[-4000:]


def test_colcon_sees_every_package_of_the_graph_with_its_dependencies():
    r = run(str(BIN / "colcon"), "--log-base", os.devnull, "list", "--base-paths", "ros_ws/src")
    assert r.returncode == 0, r.stderr[-2000:]
    found = {line.split("\t")[0]: line.split("\t")[-1] for line in r.stdout.splitlines() if line.strip()}
    # (each once: msgs/rosbag2_interfaces, vendored inside msgs/, is found by its own link only)
    assert sorted(line.split("\t")[0] for line in r.stdout.splitlines() if line.strip()) == sorted(found)
    assert found == {
        "hmr_msgs": "(ros.ament_cmake)",
        "rosbag2_interfaces": "(ros.ament_cmake)",
        "hmr_runtime": "(ros.ament_python)",
        "sim_nodes": "(ros.ament_python)",
        "control_nodes": "(ros.ament_python)",
    }
    # control_nodes builds on the runtime and the messages only, never on the simulator
    r = run(
        str(BIN / "colcon"),
        "--log-base",
        os.devnull,
        "list",
        "--base-paths",
        "ros_ws/src",
        "--packages-up-to",
        "control_nodes",
        "--names-only",
    )
    assert set(r.stdout.split()) == {"hmr_msgs", "hmr_runtime", "control_nodes"}


def test_every_test_module_has_a_basename_of_its_own():
    """pytest (rootdir-relative imports, no __init__.py) stops `make test` at collection when two
    test modules share a basename: it happened twice (tests/dds/test_watchdogs.py, test_auth.py)."""
    names = [p.name for p in (REPO / "tests").rglob("test_*.py")]
    assert sorted(n for n in set(names) if names.count(n) > 1) == []
