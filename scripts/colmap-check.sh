#!/usr/bin/env bash
# Acceptance check of the rig's scenes (issue #11) with COLMAP 3.8's own CPU
# pipeline, as a new user would run it: 30 orbit views of the builtin
# courtyard at 1280x960 (mvg-render), colmap feature_extractor +
# exhaustive_matcher (which verifies the pairs geometrically), then every
# verified inlier match of database.db's two_view_geometries is scored against
# the rig's true depth and poses by mvg-eval (correct: the first keypoint
# transferred through the true depth and poses lands within 2 px of the second
# and is not occluded there). Passes when >= 97% are correct and no verified
# pair joins two views that share no gt track (no common surface point among
# the rig's --points-per-view samples of each view).
#
# Usage: scripts/colmap-check.sh [OUT_DIR]   (env: BIN=build/bin SEED=11 THREADS=2 VIEWS=30 SIZE=1280x960)
# Takes minutes on 2 cores (SIFT extraction of 30 images at 1280x960).
set -euo pipefail
bin=${BIN:-build/bin}
out=${1:-/tmp/mvg-colmap-check}
seed=${SEED:-11}
threads=${THREADS:-2}
views=${VIEWS:-30}
size=${SIZE:-1280x960}
command -v colmap > /dev/null || { echo "colmap-check: colmap not installed" >&2; exit 1; }
[ -x "$bin/mvg-render" ] && [ -x "$bin/mvg-eval" ] || { echo "colmap-check: build mvg-render and mvg-eval first ($bin)" >&2; exit 1; }
rm -rf "$out"
mkdir -p "$out"
echo "[1/4] mvg-render: $views orbit views of builtin at $size, seed $seed" >&2
"$bin/mvg-render" -q --scene builtin --trajectory orbit --views "$views" --size "$size" --seed "$seed" \
    --points-per-view 2000 --threads "$threads" --out "$out/rig"
echo "[2/4] colmap feature_extractor (CPU)" >&2
colmap feature_extractor --database_path "$out/database.db" --image_path "$out/rig/images" \
    --ImageReader.single_camera 1 --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads "$threads" \
    > "$out/extractor.log" 2>&1
echo "[3/4] colmap exhaustive_matcher (CPU, geometric verification)" >&2
colmap exhaustive_matcher --database_path "$out/database.db" --SiftMatching.use_gpu 0 \
    --SiftMatching.num_threads "$threads" > "$out/matcher.log" 2>&1
echo "[4/4] mvg-eval matches: verified matches against the rig's truth" >&2
"$bin/mvg-eval" matches --colmap-db "$out/database.db" --gt "$out/rig" --threads "$threads" --json "$out/score.json"
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
score = json.load(open(out + "/score.json"))["verified"]
# gt/images.txt: an image line (IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME), then its POINTS2D (X Y POINT3D_ID)*.
points = {}
lines = [l for l in open(out + "/rig/gt/images.txt") if not l.startswith("#")]
for head, obs in zip(lines[0::2], lines[1::2]):
    name = head.split()[9]
    ids = obs.split()[2::3]
    points[name] = {i for i in ids if i != "-1"}
pairs = [p for p in score["pairs"] if p["matches"] > 0]
unrelated = [p for p in pairs if not (points[p["name1"]] & points[p["name2"]])]
print("verified pairs %d, verified matches %d, correct %d (%.2f%%)" %
      (len(pairs), score["matches"], score["correct"], 100 * score["precision"]))
worst = sorted(pairs, key=lambda p: p["precision"])[:5]
print("worst pairs: " + ", ".join("%s-%s %d/%d" % (p["name1"][:6], p["name2"][:6], p["correct"], p["matches"]) for p in worst))
print("verified pairs without a common gt track: %d" % len(unrelated))
for p in unrelated:
    print("  %s %s: %d matches, %d correct" % (p["name1"], p["name2"], p["matches"], p["correct"]))
ok = score["precision"] >= 0.97 and not unrelated
print("colmap-check: " + ("PASS" if ok else "FAIL") + " (>= 97% correct, no pair without common surface)")
sys.exit(0 if ok else 1)
PY
