"""pyflakes-level checks over the whole tree (undefined names, unused imports and variables,
syntax errors): the cheap class of bug that no other test reliably catches."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_ruff_pyflakes_rules_are_clean() -> None:
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed (it is a test dependency: pip install -e '.[test]')")
    r = subprocess.run(
        [ruff, "check", "--select", "F,E9", "--output-format", "concise", "."],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stdout + r.stderr
