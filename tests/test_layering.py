"""The layers of design.md: domain code never imports the runtime (or DDS, or the experiments
package); node shells never import another package's node shell."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOMAIN = (
    "robot_model",
    "rnn_controller",
    "plant_sim",
    "trajectory_publisher",
    "disturbance_injector",
)
SHELLS = {"node.py"}


def imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return out


@pytest.mark.parametrize("pkg", DOMAIN)
def test_domain_code_does_not_import_middleware(pkg: str) -> None:
    files = [p for p in (ROOT / pkg).rglob("*.py") if p.name not in SHELLS]
    assert files
    for f in files:
        bad = {
            m
            for m in imports(f)
            if m.split(".")[0]
            in ("ros2_runtime", "node_suite", "cyclonedds", "rclpy", "experiments")
        }
        assert not bad, f"{f.relative_to(ROOT)} imports {sorted(bad)}"


@pytest.mark.parametrize("pkg", DOMAIN[1:])
def test_node_shells_do_not_import_each_other(pkg: str) -> None:
    shell = ROOT / pkg / "node.py"
    others = {f"{o}.node" for o in DOMAIN if o != pkg}
    bad = imports(shell) & others
    assert not bad, f"{shell.relative_to(ROOT)} imports {sorted(bad)}"


def test_the_generic_runtime_knows_nothing_of_the_suite() -> None:
    """ros2_runtime is a ROS 2 runtime for any node; the suite's own protocol (start-up
    handshake, lock-step grid, run_node) lives in node_suite, on top of it."""
    for f in (ROOT / "ros2_runtime").rglob("*.py"):
        bad = {
            m
            for m in imports(f)
            if m.split(".")[0] in ("node_suite", "experiments") or m.split(".")[0] in DOMAIN
        }
        assert not bad, f"{f.relative_to(ROOT)} imports {sorted(bad)}"


def test_clients_of_the_runtime_never_reach_into_a_backend() -> None:
    """Node shells, the suite protocol, the recorder and the composition root use the runtime's
    interface only (no ros2_runtime.dds / rclpy_backend module), so no client branches on the
    backend."""
    clients = [ROOT / p for p in ("node_suite", "bag_recorder", "experiments", *DOMAIN)]
    for d in clients:
        for f in d.rglob("*.py"):
            bad = {
                m
                for m in imports(f)
                if m.startswith(("ros2_runtime.dds", "ros2_runtime.rclpy_backend"))
            }
            assert not bad, f"{f.relative_to(ROOT)} imports {sorted(bad)}"
