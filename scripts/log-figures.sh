#!/usr/bin/env bash
# The figures of docs/robot.md's "Watching a run": the bundled navigation
# (make run's) logged to MCAP, then its fifth panorama with its features and
# its navigation plot drawn from the log alone.
# Usage: scripts/log-figures.sh [OUT_DIR]   (default docs/robot; needs a release build)
set -euo pipefail
out=${1:-docs/robot}
bin=./target/release/cataglyph
log=target/navigate.mcap
mkdir -p "$out"
$bin navigate --map maps/robot-lab.sqlite --goal 3_8 --start 6.3,1.1,45 --record "$log"
$bin log info "$log"
$bin log panorama "$log" --index 5 --out "$out/log-panorama.png"
$bin log plot "$log" --out "$out/log-plot.svg"
