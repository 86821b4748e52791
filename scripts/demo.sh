#!/usr/bin/env bash
# `make demo`, the showcase: render the builtin courtyard (16 orbit views at
# 640x480, exact truth), run the mvg chain as far as it exists (mvg-match,
# mvg-essential, mvg-sfm, mvg-bundle; scripts/colmap-regress says which) and
# COLMAP 3.8 on the same images, print the side-by-side table against the truth
# and write the plots. A few minutes on 2 cores.
# DEMO_ALL=1 then also runs the tools one by one on real and synthetic data
# (mvg-model on the Lund door and a BAL problem, scripts/demo-*.sh).
# Usage: scripts/demo.sh [BUILD]. Outputs go to BUILD/demo.
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
bin=$build/bin
root=$(cd "$(dirname "$0")/.." && pwd)
data=$root/../shared/data
out=$build/demo
rm -rf "$out" && mkdir -p "$out"
step() { printf '\n== %s\n' "$*" >&2; }

step "mvg-render: 16 orbit views of the builtin courtyard at 640x480 with their truth"
"$bin/mvg-render" -q --trajectory orbit --views 16 --image-size 640x480 --seed 1 --out "$out/scene"
step "scripts/colmap-regress: COLMAP 3.8 and the mvg chain on the same images, against the truth"
QUIET=1 BIN=$bin bash "$root/scripts/colmap-regress" "$out/scene" "$out/regress"
cat "$out/regress/report.md"
printf '\nshowcase report and plots: %s/regress/report.md, %s/regress/plots/\n' "$out" "$out" >&2
[ "${DEMO_ALL:-0}" = 1 ] || exit 0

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
