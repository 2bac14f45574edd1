"""Static checks over the whole tree, with the configuration in pyproject.toml: ruff's rule set
(pycodestyle, pyflakes, warnings, import order, bugbear, unused noqa), ruff's formatting, and
mypy over the packages (``python -m mypy`` with no arguments checks ``[tool.mypy] files``)."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: The rule groups the tree is kept clean of (pyproject.toml [tool.ruff.lint] select).
RULES = {"E", "F", "W", "I", "B", "RUF100"}


def _ruff() -> str:
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    if ruff is None:
        pytest.fail("ruff is not installed (a test dependency: bash scripts/setup.sh)")
    return ruff


def _run(cmd: list[str], stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=ROOT, input=stdin, capture_output=True, text=True, check=False)


def test_ruff_config_selects_the_rule_set() -> None:
    lint = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["ruff"]["lint"]
    assert RULES <= set(lint["select"])
    assert not RULES & set(lint.get("ignore", []))


def test_ruff_config_is_in_force() -> None:
    """A closure over a loop variable (B023) and a long line (E501) are reported: the check
    below runs the configured rules, not ruff's defaults."""
    bad = "fs = []\nfor i in range(3):\n    fs.append(lambda: i)\nx = '" + "a" * 100 + "'\n"
    r = _run([_ruff(), "check", "--output-format", "concise", "--stdin-filename", "x.py"], bad)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "B023" in r.stdout and "E501" in r.stdout, r.stdout


def test_ruff_check_is_clean() -> None:
    r = _run([_ruff(), "check", "--output-format", "concise", "."])
    assert r.returncode == 0, r.stdout + r.stderr


def test_ruff_format_is_clean() -> None:
    r = _run([_ruff(), "format", "--check", "."])
    # ruff prints a diff per file; the names (and how to fix) are what the failure needs
    lines = r.stdout.splitlines()
    names = [ln for ln in lines if "reformat" in ln or ln.strip().startswith("-->")]
    rc = r.returncode
    assert rc == 0, "\n".join(names or lines) + r.stderr + "\nfix: ruff format FILE"


def test_mypy_is_clean() -> None:
    if importlib.util.find_spec("mypy") is None:
        pytest.fail("mypy is not installed (a test dependency: bash scripts/setup.sh)")
    r = _run([sys.executable, "-m", "mypy"])
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Success" in r.stdout, r.stdout
