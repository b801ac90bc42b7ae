#!/usr/bin/env bash
# Issue 17's rooms: renders each room's grid (docs/worlds.md), builds its map
# (--skip-unreachable: without the places the robot cannot use, the box
# yard's walled-in 2_2), and runs the navigation benchmark in the
# room and in its -changed variant (the map from the original).
# Usage: scripts/eval-rooms.sh [RUNS] [OUT_DIR] [EVAL_FLAG...]
#   (default 20, target/eval-rooms; needs a release build). Flags after the
#   folder go to every `eval navigate`, and name its files: with `--no-sonar`
#   the rows are ROOM-no-sonar.json (the sonar is on by default).
set -euo pipefail
runs=${1:-20}
out=${2:-target/eval-rooms}
shift $(( $# < 2 ? $# : 2 ))
flags=("$@")
tag=$(printf '%s' "${flags[*]:-}" | tr ' ' '-' | sed 's/^-*//; s/--*/-/g')
bin=./target/release/cataglyph
mkdir -p "$out"
room() { # name grid-args...
  local name=$1; shift
  [ -f "$out/$name/dataset.json" ] || $bin render grid --world "$name" "$@" --out "$out/$name"
  [ -f "$out/$name.sqlite" ] || $bin map build --dataset "$out/$name" --out "$out/$name.sqlite" --detector mser --edges grid --skip-unreachable
  for world in "$name" "$name-changed"; do
    echo "## $world"
    local file="$out/$world${tag:+-$tag}"
    $bin eval navigate --map "$out/$name.sqlite" --world "$world" --runs "$runs" --seed 1 --json "${flags[@]}" \
      > "$file.json" 2> "$file.log"
    python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d.pop('details'); print(json.dumps(d))" "$file.json"
  done
}
room plain-room --nx 5 --ny 4 --spacing 1.0 --origin 1.0,1.0
room tiled-hall --nx 7 --ny 3 --spacing 1.0 --origin 1.0,1.0
room box-yard --nx 5 --ny 5 --spacing 1.0 --origin 1.0,1.0
room office --nx 6 --ny 3 --spacing 1.0 --origin 1.0,2.0
