#!/usr/bin/env bash
# Re-make bags/puma_butterfly_reference: the first 5 s of the PUMA 560 butterfly scenario run as
# the node suite in lock-step (every topic recorded), stored as one MCAP file with zstd chunk
# compression (rosbag2's zstd_fast preset: any MCAP reader opens it).
# tests/test_reference_bag.py checks that `rnn-analyze` on it gives rnn-sim's numbers.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
bash "$root/scripts/run_scenario.sh" "$root/scenarios/puma_butterfly.yaml" --out "$tmp/run" --duration 5.0
rm -rf "$root/bags/puma_butterfly_reference"
"$root/.venv/bin/python" -c "import sys; from experiments.bag import compress_bag; compress_bag(sys.argv[1], sys.argv[2])" \
    "$tmp/run/bag" "$root/bags/puma_butterfly_reference"
du -sh "$root/bags/puma_butterfly_reference"
