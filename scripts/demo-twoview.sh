#!/usr/bin/env bash
# The two-view chain on scenes with ground truth, a generated one and
# mvg-render's courtyard: ground-truth tracks become keypoints (0.5 px noise)
# and matches (30% outliers); then mvg-essential, mvg-triangulate (on the
# true poses) and mvg-pnp (each view removed from the triangulated model and
# registered back), with the errors against the truth.
# Usage: scripts/demo-twoview.sh BUILD OUT
set -euo pipefail
build=$(cd "${1:-build}" && pwd)
out=${2:-$build/demo}/twoview
bin=$build/bin
rm -rf "$out" && mkdir -p "$out"
step() { printf '\n-- %s\n' "$*" >&2; }

step "synthetic scene: 10 views, 0.5 px noise, 30% outlier matches"
"$bin/twoview-synth" generate "$out/scene" --seed 1 --noise-px 0.5 --outlier-ratio 0.3
scene=$out/scene

step "mvg-essential: relative pose of every pair"
"$bin/mvg-essential" --matches "$scene/matches.bin" --cameras "$scene/cameras.txt" \
  --out "$out/geometries.txt" --threads 2 --max-error-px 2
"$bin/twoview-synth" evaluate "$scene" --geometries "$out/geometries.txt"

step "mvg-triangulate: points3D on the true poses"
"$bin/mvg-triangulate" --model "$scene/poses_only" --matches "$scene/matches.bin" \
  --out "$out/triangulated" --threads 2 --max-epipolar-error-px 2 --max-error-px 2
"$bin/twoview-synth" evaluate "$scene" --points "$out/triangulated"

step "mvg-pnp: 2D-3D correspondences (30% outliers) of every view"
"$bin/mvg-pnp" --correspondences "$scene/correspondences.txt" --cameras "$scene/cameras.txt" \
  --out "$out/poses.txt" --threads 2
"$bin/twoview-synth" evaluate "$scene" --poses "$out/poses.txt"

step "mvg-pnp: each view removed from the triangulated model and registered back from its matches"
: > "$out/registered_poses.txt"
for view in $(awk '$1 == "IMAGE" {print $4}' "$scene/matches.txt"); do
  "$bin/twoview-synth" drop "$out/triangulated" "$view" "$out/without/$view"
  "$bin/mvg-pnp" -q --model "$out/without/$view" --matches "$scene/matches.bin" \
    --out "$out/registered/$view" --out-poses "$out/registered/$view.poses.txt"
  grep -v '^#' "$out/registered/$view.poses.txt" >> "$out/registered_poses.txt"
done
"$bin/twoview-synth" evaluate "$scene" --poses "$out/registered_poses.txt"

step "rendered courtyard (mvg-render, 10 orbit views, 1024x768): its gt/ tracks, 0.5 px noise, 30% outlier matches"
"$bin/mvg-render" -q --views 10 --image-size 1024x768 --camera-model SIMPLE_RADIAL --camera-params 800,512,384,-0.03 --points-per-view 300 \
  --supersample 1 --seed 1 --out "$out/courtyard/render"
"$bin/twoview-synth" from-render "$out/courtyard/render/gt" "$out/courtyard" --seed 1
court=$out/courtyard
"$bin/mvg-essential" -q --matches "$court/matches.bin" --cameras "$court/cameras.txt" \
  --out "$court/geometries.txt" --threads 2 --max-error-px 2
"$bin/twoview-synth" evaluate "$court" --geometries "$court/geometries.txt"
"$bin/mvg-triangulate" -q --model "$court/poses_only" --matches "$court/matches.bin" \
  --out "$court/triangulated" --threads 2 --max-epipolar-error-px 2 --max-error-px 2
"$bin/twoview-synth" evaluate "$court" --points "$court/triangulated"
"$bin/mvg-pnp" -q --correspondences "$court/correspondences.txt" --cameras "$court/cameras.txt" \
  --out "$court/poses.txt" --threads 2
"$bin/twoview-synth" evaluate "$court" --poses "$court/poses.txt"
