#!/usr/bin/env bash
# Demo stage: render a chessboard sequence with a known OPENCV camera, then
# calibrate from the images alone and score against the render's truth; the
# same with a ChArUco board (builtin:charuco, --board charuco:...).
# Usage: scripts/demo-calibrate.sh BUILD OUT
set -euo pipefail
bin=$1/bin
out=$2/calibrate
[ -x "$bin/mvg-render" ] && [ -x "$bin/mvg-calibrate" ] || { echo "demo-calibrate: tools not built, skipped" >&2; exit 0; }
mkdir -p "$out"
"$bin/mvg-render" -q --scene builtin:chessboard --board chessboard:12x9:0.025 --views 20 --image-size 1280x960 \
  --camera-model OPENCV --camera-params 1000,1002,645.3,478.2,-0.22,0.06,0.0008,-0.0005 --supersample 3 --seed 3 --out "$out/render"
"$bin/mvg-calibrate" --images "$out/render/images" --board chessboard:12x9:0.025 --camera-model OPENCV \
  --out "$out/cameras.txt" --report "$out/report.json" --plots "$out/plots" --compare "$out/render/gt/cameras.txt"
echo "calibration plots: $out/plots/residuals.png $out/plots/distortion.png" >&2
# ChArUco: 20 partly visible views of a 22x16-square board (squares counted,
# not inner corners) that cover the whole image of a 148-degree fisheye.
"$bin/mvg-render" -q --scene builtin:charuco --board charuco:22x16:0.025:0.0175:DICT_5X5_250 --trajectory cover --views 20 \
  --image-size 1280x960 --camera-model OPENCV_FISHEYE --camera-params 600,601,641.2,481.7,0.03,-0.01,0.002,-0.0003 --supersample 2 --seed 3 \
  --out "$out/charuco"
"$bin/mvg-calibrate" --images "$out/charuco/images" --board charuco:22x16:0.025:0.0175:DICT_5X5_250 \
  --camera-model OPENCV_FISHEYE --out "$out/charuco_cameras.txt" --report "$out/charuco_report.json" \
  --compare "$out/charuco/gt/cameras.txt"
