#!/usr/bin/env bash
# What the verified geometry says a little way off a place, by model: the
# plain room's place 4_1 (5.0, 2.0), panoramas rendered 0.2 and 0.4 m off it
# in eight directions (the robot facing 20 degrees), each localised in the
# room's map with the eight-point and the planar model. Prints a markdown
# table: the best place, the median parallax of its inliers (degrees) and the
# error of its direction towards 4_1 (degrees; "-" where it names another
# place or gives no direction).
# Usage: scripts/arrival-offsets.sh [OUT_DIR]   (needs a release build and
#   the room's map of scripts/eval-rooms.sh in target/eval-rooms)
set -euo pipefail
out=${1:-target/arrival-offsets}
bin=./target/release/cataglyph
map=target/eval-rooms/plain-room.sqlite
[ -f "$map" ] || { echo "no $map: run scripts/eval-rooms.sh first" >&2; exit 1; }
mkdir -p "$out"
echo "| offset | towards | eight-point: place, parallax, direction error | planar: place, parallax, direction error |"
echo "|---|---|---|---|"
for d in 0.2 0.4; do
  for dir in 0 45 90 135 180 225 270 315; do
    read -r x y < <(python3 -c "import math; a=math.radians($dir); print(5.0+$d*math.cos(a), 2.0+$d*math.sin(a))")
    pano="$out/$d-$dir.png"
    [ -f "$pano" ] || $bin render panorama --world plain-room --at "$x,$y,20" --out "$pano" >/dev/null 2>&1
    row="| $d m | $dir |"
    for model in eight-point planar; do
      row="$row $($bin localize --map "$map" --panorama "$pano" --model "$model" --json --top 1 | python3 -c "
import json, sys
h = json.load(sys.stdin)['hypotheses']
if not h:
    print('none |'); sys.exit()
h = h[0]
# Towards the place: the offset reversed, in the frame of a robot facing 20 degrees.
want = ($dir + 180 - 20) % 360
err = '-' if h['name'] != '4_1' or h['direction_deg'] is None else '%.0f' % abs((h['direction_deg'] - want + 540) % 360 - 180)
print('%s, %.2f, %s |' % (h['name'], h['parallax_deg'], err))")"
    done
    echo "$row"
  done
done
