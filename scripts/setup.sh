#!/usr/bin/env bash
# Creates .venv in the project's root (if missing) and installs the project with its test
# dependencies into it. Idempotent: a second run only checks that the install is current.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
py="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
    echo "[setup] creating .venv with $($py --version)"
    "$py" -m venv .venv
fi
stamp=.venv/.installed-$(sha1sum pyproject.toml | cut -c1-12)
if [ ! -f "$stamp" ]; then
    echo "[setup] installing the project and its dependencies into .venv (a few minutes once)"
    .venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip >/dev/null
    .venv/bin/python -m pip install -q --disable-pip-version-check -e ".[test]" 2> >(grep -v "is neither a file nor a directory" >&2)
    rm -f .venv/.installed-*
    touch "$stamp"
fi
