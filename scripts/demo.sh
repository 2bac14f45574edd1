#!/usr/bin/env bash
# The main job: set up .venv, run the PUMA 560 butterfly scenario and print its report.
#   bash scripts/demo.sh [OUT_DIR]        (default out/demo)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
out="${1:-$root/out/demo}"
exec "$root/.venv/bin/rnn-sim" "$root/scenarios/puma_butterfly.yaml" --out "$out"
