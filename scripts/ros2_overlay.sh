#!/usr/bin/env bash
# Make the suite's executables visible to `ros2 run` on a ROS 2 Jazzy machine.
#
#   bash scripts/ros2_overlay.sh [PREFIX]     (default: .venv)
#   export AMENT_PREFIX_PATH="$PREFIX:$AMENT_PREFIX_PATH"
#   ros2 run rnn_controller rnn_controller --ros-args --params-file scenarios/puma_butterfly.yaml
#
# Writes what ros2cli looks for (ros2-wire.md §8): the ament index marker
# PREFIX/share/ament_index/resource_index/packages/<pkg>, PREFIX/share/<pkg>/package.xml, and
# PREFIX/lib/<pkg>/<exe> linked to the console scripts of .venv. For rclpy to be found, create the
# venv on a ROS machine with access to its packages (PYTHON="python3" with ROS sourced, and
# `python3 -m venv --system-site-packages .venv` before scripts/setup.sh).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
prefix="${1:-$root/.venv}"
mkdir -p "$prefix"
prefix="$(cd "$prefix" && pwd)"
declare -A exes=(
    [trajectory_publisher]="trajectory_publisher"
    [disturbance_injector]="disturbance_injector"
    [rnn_controller]="rnn_controller"
    [plant_sim]="plant_sim"
    [experiments]="rnn-record rnn-analyze rnn-sim rnn-reproduce"
)
for pkg in "${!exes[@]}"; do
    mkdir -p "$prefix/share/ament_index/resource_index/packages" "$prefix/share/$pkg" "$prefix/lib/$pkg"
    : > "$prefix/share/ament_index/resource_index/packages/$pkg"
    cp "$root/packaging/$pkg.package.xml" "$prefix/share/$pkg/package.xml"
    for exe in ${exes[$pkg]}; do
        [ -x "$root/.venv/bin/$exe" ] || { echo "ros2_overlay.sh: $root/.venv/bin/$exe missing: run scripts/setup.sh" >&2; exit 1; }
        ln -sf "$root/.venv/bin/$exe" "$prefix/lib/$pkg/$exe"
    done
done
echo "export AMENT_PREFIX_PATH=\"$prefix\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}\""
