#!/usr/bin/env bash
# The main job: set up .venv, run the PUMA 560 butterfly scenario as the node suite (one process
# per node over DDS on 127.0.0.1, lock-step), record its bag, and print the report.
#   bash scripts/demo.sh [OUT_DIR]        (default out/demo; the bag is OUT_DIR/bag)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
out="${1:-$root/out/demo}"
rm -rf "$out"
bash "$root/scripts/run_scenario.sh" "$root/scenarios/puma_butterfly.yaml" --out "$out"
echo "figures: $out/overview.png (and $out/*.png); metrics: $out/metrics.json; bag: $out/bag"
