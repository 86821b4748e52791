#!/usr/bin/env bash
# Demo stage: render a chessboard sequence with a known OPENCV camera, then
# calibrate from the images alone and score against the render's truth.
# Usage: scripts/demo-calibrate.sh BUILD OUT
set -euo pipefail
bin=$1/bin
out=$2/calibrate
[ -x "$bin/mvg-render" ] && [ -x "$bin/mvg-calibrate" ] || { echo "demo-calibrate: tools not built, skipped" >&2; exit 0; }
mkdir -p "$out"
"$bin/mvg-render" -q --scene builtin:chessboard --board 12x9:0.025 --views 20 --size 1280x960 \
  --camera OPENCV:1000,1002,645.3,478.2,-0.22,0.06,0.0008,-0.0005 --supersample 3 --seed 3 --out "$out/render"
"$bin/mvg-calibrate" --images "$out/render/images" --board chessboard:12x9:0.025 --model OPENCV \
  --out "$out/cameras.txt" --report "$out/report.json" --plots "$out/plots" --compare "$out/render/gt/cameras.txt"
echo "calibration plots: $out/plots/residuals.png $out/plots/distortion.png" >&2
