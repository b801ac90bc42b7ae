#!/usr/bin/env bash
# Rebuilds both bundled maps from fresh renders, in a scratch folder outside the
# checkout (the textures come from the binary), and checks that each comes out
# byte for byte as the committed one.
# Usage: scripts/rebuild-maps.sh   (needs a release build; make check-maps)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${CARGO_TARGET_DIR:-$root/target}/release/cataglyph
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
build() { # name world map-build-flags render-grid-args...
  local name=$1 world=$2 flags=$3; shift 3
  "$bin" render grid --world "$world" "$@" --out "$name" >/dev/null
  # shellcheck disable=SC2086 # the flags are words
  "$bin" map build --dataset "$name" --out "$name.sqlite" --detector mser --edges grid $flags >/dev/null
  local want got
  want=$(sha256sum "$root/maps/$name.sqlite" | cut -d' ' -f1)
  got=$(sha256sum "$name.sqlite" | cut -d' ' -f1)
  if [ "$want" != "$got" ]; then
    echo "$name: rebuilt $got, committed $want" >&2
    return 1
  fi
  echo "$name: $got (same as committed)"
}
build robot-lab robot-lab "" --nx 4 --ny 9 --spacing 1.0 --origin 6.25,1.0
build square-room square-room --skip-unreachable --nx 5 --ny 4 --spacing 0.5 --origin 1.0,0.95
