#!/usr/bin/env bash
# ctest Regress.MvgAgainstColmap (label `regress`): scripts/colmap-regress on a
# small rendered scene (12 orbit views of the builtin courtyard at 320x240),
# checked against the rig's truth. Fails when COLMAP's result is not what this
# scene gives (the expectations below), or when mvg is worse than COLMAP by
# more than the stated margins, or when the mvg column is not its own chain
# (mvg-match, mvg-sfm, mvg-bundle: report.json mvg.chain).
#
# Usage: tests/regress/colmap_regress_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
root=$(cd "$1" && pwd)
bin=$(cd "$2" && pwd)
work=$(mktemp -d /tmp/mvg-regress-test.XXXXXX)
trap 'rm -rf "$work"' EXIT
"$bin/mvg-render" -q --trajectory orbit --views 12 --image-size 320x240 --seed 22 --threads 2 --out "$work/rig"
# The full mvg chain: mvg-match --verify, mvg-sfm, mvg-bundle (CHAIN=auto
# with every tool built). On this orbit (30 degrees between views) some new
# images see fewer points3D than PnP needs; mvg-sfm registers them from their
# verified pair (docs/sfm.md), where PnP alone splits the orbit into 4 + 3
# views.
CHAIN=auto QUIET=1 BIN=$bin THREADS=2 "$root/scripts/colmap-regress" "$work/rig" "$work/regress"
cat "$work/regress/report.md"
python3 - "$work/regress/report.json" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
colmap, mvg = report["colmap"], report["mvg"]
# What COLMAP 3.8 gives on this scene (observed in three runs: 12 / 12 views,
# AUC@5 96.1-97.3%, median rotation error 0.084-0.162 deg: COLMAP 3.8 is not
# deterministic); bounds well outside that, so its run-to-run variation does
# not fail the test.
kColmapMinAuc5 = 0.80
kColmapMaxMedianRotationDeg = 0.3
# mvg's own bounds against the truth (#15's acceptance is 0.05 deg and 0.1% at
# 640x480 and more views; this scene, 320x240 with 12 views, gave 0.0645 deg
# and 0.041% with SIMPLE_PINHOLE, focal length unknown).
kMvgMaxMedianRotationDeg = 0.1
kMvgMaxMedianCenter = 0.001
# mvg may be worse than COLMAP by at most these margins.
kAucMargin = 0.02                 # AUC at 1, 2, 5, 10 degrees: 2 percentage points
kMedianRotationMarginDeg = 0.02   # median rotation error
kMedianCenterMargin = 0.001       # median centre error, 0.1% of the scene extent
failures = []
def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)
check(colmap["status"] == "ok", "COLMAP ran: " + colmap["status"])
check(mvg["status"] == "ok", "mvg ran: " + mvg["status"])
if not failures:
    views = report["reference_images"]
    check(colmap["registered"] == views, f"COLMAP registered every view: {colmap['registered']} / {views}")
    check(colmap["auc"]["5"] >= kColmapMinAuc5, f"COLMAP AUC@5 {colmap['auc']['5']:.4f} >= {kColmapMinAuc5}")
    check(colmap["median_rotation_error_deg"] <= kColmapMaxMedianRotationDeg,
          f"COLMAP median rotation error {colmap['median_rotation_error_deg']:.4f} <= {kColmapMaxMedianRotationDeg} deg")
    check(mvg["registered"] == views, f"mvg registered every view: {mvg['registered']} / {views}")
    check(mvg["median_rotation_error_deg"] <= kMvgMaxMedianRotationDeg,
          f"mvg median rotation error {mvg['median_rotation_error_deg']:.4f} <= {kMvgMaxMedianRotationDeg} deg")
    check(mvg["median_center_error_relative"] <= kMvgMaxMedianCenter,
          f"mvg median centre error {mvg['median_center_error_relative']:.6f} <= {kMvgMaxMedianCenter} (of the extent)")
    check(mvg["registered"] >= colmap["registered"], f"mvg registered {mvg['registered']} >= COLMAP's {colmap['registered']}")
    for t in ("1", "2", "5", "10"):
        check(mvg["auc"][t] >= colmap["auc"][t] - kAucMargin,
              f"mvg AUC@{t} {mvg['auc'][t]:.4f} >= COLMAP's {colmap['auc'][t]:.4f} - {kAucMargin}")
    check(mvg["median_rotation_error_deg"] <= colmap["median_rotation_error_deg"] + kMedianRotationMarginDeg,
          f"mvg median rotation error {mvg['median_rotation_error_deg']:.4f} <= COLMAP's "
          f"{colmap['median_rotation_error_deg']:.4f} + {kMedianRotationMarginDeg} deg")
    check(mvg["median_center_error_relative"] <= colmap["median_center_error_relative"] + kMedianCenterMargin,
          f"mvg median centre error {mvg['median_center_error_relative']:.6f} <= COLMAP's "
          f"{colmap['median_center_error_relative']:.6f} + {kMedianCenterMargin} (of the extent)")
    check(mvg["chain"].startswith("matches: mvg-match, poses: mvg-sfm"), "mvg ran its own chain: " + mvg["chain"])
print("mvg chain: " + mvg["chain"])
sys.exit(1 if failures else 0)
PY
