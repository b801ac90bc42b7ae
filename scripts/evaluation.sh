#!/usr/bin/env bash
# Renders the evaluation grids of docs/evaluation.md and homes every pair of each.
# Usage: scripts/evaluation.sh [OUT_DIR]   (default target/eval; needs a release build)
set -euo pipefail
out=${1:-target/eval}
bin=./target/release/cataglyph
mkdir -p "$out"
grid() { # name world args...
  local name=$1 world=$2; shift 2
  [ -f "$out/$name/dataset.json" ] || $bin render grid --world "$world" "$@" --out "$out/$name"
}
grid square-room square-room --nx 5 --ny 4 --spacing 0.5 --origin 1.0,0.95
grid robot-lab crates/render/worlds/robot-lab.json --nx 4 --ny 9 --spacing 1.0 --origin 6.25,1.0
grid corridor crates/render/worlds/corridor.json --nx 2 --ny 30 --spacing 0.6 --origin 0.8,2.0
for v in vardy-lab vardy-lab-dim vardy-lab-bright vardy-lab-side vardy-lab-object; do
  grid "$v" "$v" --nx 10 --ny 17 --spacing 0.3 --mirror
done
for name in square-room robot-lab corridor; do
  echo "## $name"
  $bin eval homing --dataset "$out/$name" --detector all --band all,upper,lower,deg:20,deg:10 \
    --plot "$out/$name.svg"
  echo "## $name, every homing signal (MSER)"
  $bin eval homing --dataset "$out/$name" --detector mser --signal all --band deg:20,deg:10
done
for v in vardy-lab vardy-lab-dim vardy-lab-bright vardy-lab-side vardy-lab-object; do
  echo "## $v (mirror camera)"
  $bin eval homing --dataset "$out/$v" --detector all --band all,deg:10,deg:15,deg:20,deg:30 --plot "$out/$v.svg"
done
