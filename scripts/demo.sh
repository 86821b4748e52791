#!/usr/bin/env bash
# `make demo`: the main job end to end on real and synthetic data, printing what
# each step measured. Usage: scripts/demo.sh [BUILD]. Outputs go to BUILD/demo.
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
bin=$build/bin
root=$(cd "$(dirname "$0")/.." && pwd)
data=$root/../shared/data
out=$build/demo
rm -rf "$out" && mkdir -p "$out"
step() { printf '\n== %s\n' "$*" >&2; }

if [ -d "$data/lund_door/colmap_reference" ]; then
  step "mvg-model: the Lund door COLMAP reference model"
  "$bin/mvg-model" stats "$data/lund_door/colmap_reference"
  "$bin/mvg-model" check "$data/lund_door/colmap_reference"
  "$bin/mvg-model" convert "$data/lund_door/colmap_reference" "$out/lund_bin" --format bin
  "$bin/mvg-model" convert "$data/lund_door/colmap_reference" "$out/lund.ply" --format ply --ply-cameras
  step "mvg-model: a real BAL problem as a COLMAP model"
  "$bin/mvg-model" convert "$data/bal/ladybug-49-1800-pre.txt" "$out/ladybug" --format txt
  "$bin/mvg-model" stats "$out/ladybug"
fi

# Later stages join as their tools land.
for stage in "$root"/scripts/demo-*.sh; do
  [ -e "$stage" ] || continue
  step "$(basename "$stage")"
  bash "$stage" "$build" "$out"
done
printf '\ndemo outputs are in %s\n' "$out" >&2
