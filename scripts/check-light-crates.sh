#!/usr/bin/env bash
# The crates that must build without the heavy dependencies: no OpenCV, tokio,
# serial ports or plotters anywhere in their normal dependency tree, so that
# each can be used (and its tests run) on its own.
# Usage: scripts/check-light-crates.sh   (run by make test)
set -euo pipefail
cd "$(dirname "$0")/.."
heavy='^(opencv|opencv-binding-generator|tokio|tokio-serial|serialport|plotters)$'
status=0
for crate in cataglyph-core cataglyph-homing cataglyph-planner cataglyph-map cataglyph-pointworld cataglyph-render; do
  found=$(cargo tree -p "$crate" -e normal,build --prefix none | awk '{print $1}' | grep -E "$heavy" | sort -u | tr '\n' ' ' || true)
  if [ -n "$found" ]; then
    echo "$crate depends on: $found" >&2
    status=1
  else
    echo "$crate: no OpenCV, tokio, serial or plotters"
  fi
done
exit $status
