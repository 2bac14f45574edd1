"""scripts/ros2_overlay.sh lays out what `ros2 run` looks up (no ROS here: the lookup is
reproduced as ros2cli does it, ros2-wire.md §8), and the executables found are the nodes."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def ros2run_lookup(package: str, executable: str, ament_prefix_path: str) -> Path:
    """ament_index get_package_prefix + ros2run get_executable_path."""
    for prefix in ament_prefix_path.split(os.pathsep):
        marker = Path(prefix) / "share" / "ament_index" / "resource_index" / "packages" / package
        if marker.is_file():
            base = Path(prefix) / "lib" / package
            hits = [p for p in base.rglob(executable) if p.is_file() and os.access(p, os.X_OK)]
            if len(hits) != 1:
                raise LookupError(f"{len(hits)} executables {executable!r} in {base}")
            return hits[0]
    raise LookupError(f"package {package!r} not found")


@pytest.mark.parametrize(
    ("pkg", "exe"),
    [
        ("trajectory_publisher", "trajectory_publisher"),
        ("disturbance_injector", "disturbance_injector"),
        ("rnn_controller", "rnn_controller"),
        ("plant_sim", "plant_sim"),
        ("experiments", "rnn-record"),
    ],
)
def test_overlay_gives_ros2_run_the_suites_executables(tmp_path: Path, pkg: str, exe: str) -> None:
    r = subprocess.run(
        ["bash", str(ROOT / "scripts" / "ros2_overlay.sh"), str(tmp_path)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert str(tmp_path) in r.stdout
    path = ros2run_lookup(pkg, exe, f"/nonexistent{os.pathsep}{tmp_path}")
    xml = (tmp_path / "share" / pkg / "package.xml").read_text()
    assert f"<name>{pkg}</name>" in xml and "<build_type>ament_python</build_type>" in xml
    if pkg != "experiments":
        out = subprocess.run(
            [
                str(path),
                "--ros-args",
                "-p",
                "robot:=ur3",
                "-p",
                "path:=spiral",
                "-p",
                "kind:=storm",
            ],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        assert out.returncode == 2 and out.stderr.strip().splitlines()[-1].startswith(
            f"{exe}: error:"
        )
