#!/usr/bin/env bash
# ctest Regress.ReportRoundTrip: scripts/regress/report.py on a colmap-regress
# output folder made by hand (no COLMAP run): report.json carries exactly the
# stage times and mvg-eval figures it was given (docs/formats.md,
# "colmap-regress report"), a failed pipeline is reported as failed with no
# figures, report.md is re-made identically from report.json alone
# (report.py --markdown), and a damaged report.json is an error.
#
# Usage: tests/regress/report_test.sh SOURCE_DIR
set -euo pipefail
root=$(cd "$1" && pwd)
work=$(mktemp -d /tmp/mvg-report-test.XXXXXX)
trap 'rm -rf "$work"' EXIT
scene=$work/rig
out=$work/regress
mkdir -p "$scene/gt" "$scene/images" "$out/times" "$out/colmap" "$out/mvg"
printf '# Camera list\n1 OPENCV 320 240 288 288 160 120 0.01 0 0 0\n' > "$scene/gt/cameras.txt"
for k in 1 2 3; do : > "$scene/images/view_$k.png"; done
echo SIMPLE_RADIAL > "$out/CAMERA_MODEL"
echo "mvg-match --verify, mvg-sfm, mvg-bundle" > "$out/mvg/CHAIN"
# GNU time "%e %M" (wall seconds, peak KiB); a failed stage has a status line first.
echo "1.25 20480" > "$out/times/colmap.feature_extractor"
echo "2.50 40960" > "$out/times/colmap.exhaustive_matcher"
printf 'Command exited with non-zero status 1\n0.75 10240\n' > "$out/times/colmap.mapper"
echo mapper > "$out/colmap/FAILED"
echo "0.50 30720" > "$out/times/mvg.match"
echo "0.25 51200" > "$out/times/mvg.sfm"
echo "0.125 12288" > "$out/times/mvg.bundle"
cat > "$out/mvg/eval.json" <<'JSON'
{"registered": 3, "reference_images": 3, "registered_fraction": 1.0,
 "auc": {"1": 0.9, "2": 0.95, "5": 0.98, "10": 0.99}, "median_rotation_error_deg": 0.0123,
 "mean_rotation_error_deg": 0.02, "median_center_error": 0.001, "median_center_error_relative": 0.0004,
 "points3D": 1234, "mean_reprojection_error_px": 0.456, "mean_track_length": 3.21, "extent": 10.5,
 "not_copied": 7}
JSON
python3 "$root/scripts/regress/report.py" "$out" "$scene" 2
python3 - "$out/report.json" "$scene" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
expect = {"tool": "colmap-regress", "scene": sys.argv[2], "threads": 2, "rig_camera_model": "OPENCV",
          "camera_model": "SIMPLE_RADIAL", "reference_images": 3}
for key, value in expect.items():
    assert report[key] == value, (key, report[key], value)
colmap, mvg = report["colmap"], report["mvg"]
assert colmap["status"] == "failed: mapper", colmap["status"]
assert [s["stage"] for s in colmap["stages"]] == ["feature_extractor", "exhaustive_matcher", "mapper"]
assert colmap["time_s"] == 4.5 and colmap["peak_memory_mb"] == 40.0, colmap
assert "registered" not in colmap and "plots" not in colmap, colmap
assert mvg["status"] == "ok" and mvg["chain"] == "mvg-match --verify, mvg-sfm, mvg-bundle", mvg
assert [s["stage"] for s in mvg["stages"]] == ["match", "sfm", "bundle"], mvg["stages"]
assert [s["peak_memory_mb"] for s in mvg["stages"]] == [30.0, 50.0, 12.0], mvg["stages"]
assert mvg["time_s"] == 0.88 and mvg["peak_memory_mb"] == 50.0, mvg
assert mvg["auc"]["5"] == 0.98 and mvg["points3D"] == 1234 and mvg["extent"] == 10.5, mvg
assert "not_copied" not in mvg and mvg["plots"] == "plots/mvg", mvg
PY
python3 "$root/scripts/regress/report.py" --markdown "$out/report.json" > "$work/remade.md"
cmp "$out/report.md" "$work/remade.md"
grep -q '| registered | - | 3 / 3 |' "$out/report.md"
grep -q '| AUC@5 deg (%) | - | 98.00 |' "$out/report.md"
head -c 100 "$out/report.json" > "$work/truncated.json"
if python3 "$root/scripts/regress/report.py" --markdown "$work/truncated.json" 2> "$work/err"; then
  echo "a truncated report.json was accepted" >&2; exit 1
fi
grep -q "^error: $work/truncated.json" "$work/err"
echo "report round trip: ok"
