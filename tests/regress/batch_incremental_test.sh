#!/usr/bin/env bash
# ctest Regress.BatchIncremental (label `regress`): scripts/batch/Makefile
# redoes only what changed. Two tiny scenes are rendered through the batch's
# own rendering targets; running again renders nothing (every output keeps its
# modification time); editing one scene's line in the list re-renders that
# scene only, and the edit shows in its images. The regression of a scene
# (OUT/NAME/regress/report.json) depends on its rendering by a plain file
# prerequisite, so it follows; that no-op re-run of a whole batch is checked by
# Regress.DistributedBatch. Nothing here runs COLMAP, so it takes seconds.
#
# Usage: tests/regress/batch_incremental_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
root=$(cd "$1" && pwd)
bin=$(cd "$2" && pwd)
fail() { echo "FAIL: $*" >&2; exit 1; }
work=$(mktemp -d /tmp/mvg-batch-incremental.XXXXXX)
trap 'rm -rf "$work"' EXIT
scenes=$work/scenes.txt
cat > "$scenes" <<'LIST'
# two tiny forward walks
a   --trajectory forward --views 4 --image-size 80x60 --min-overlap 0 --seed 21
b   --trajectory forward --views 4 --image-size 80x60 --min-overlap 0 --seed 22
LIST
out=$work/out
rigs="$out/a/rig/manifest.json $out/b/rig/manifest.json"
render() { make -f "$root/scripts/batch/Makefile" SCENES="$scenes" OUT="$out" BIN="$bin" THREADS=1 $rigs 2>&1; }
stamps() { (cd "$out" && find . -type f ! -path './*/render.args.tmp' -printf '%p %T@\n' | sort); }

echo "[1/3] first run renders both scenes" >&2
log=$(render) || fail "first run failed: $log"
[ "$(grep -c 'mvg-render' <<< "$log")" -eq 2 ] || fail "expected 2 renderings, got: $log"
before=$(stamps)
md5_b=$(cat "$out"/b/rig/images/*.png | md5sum)

echo "[2/3] second run, nothing changed: nothing is redone" >&2
sleep 1.1  # so that anything rewritten would get a later modification time
log=$(render) || fail "second run failed: $log"
! grep -q 'mvg-render' <<< "$log" || fail "nothing changed but it rendered again: $log"
[ "$(stamps)" = "$before" ] || fail "nothing changed but files were rewritten: $(diff <(echo "$before") <(stamps))"

echo "[3/3] scene b's line edited: b alone is re-rendered" >&2
sed -i 's/--seed 22/--seed 23/' "$scenes"
log=$(render) || fail "third run failed: $log"
[ "$(grep -c 'mvg-render' <<< "$log")" -eq 1 ] && grep -q "$out/b/rig.tmp" <<< "$log" ||
  fail "expected scene b alone re-rendered, got: $log"
after=$(stamps)
[ "$(grep '^\./a/' <<< "$after")" = "$(grep '^\./a/' <<< "$before")" ] || fail "scene a was touched by b's edit"
[ "$(grep '^\./b/render.args ' <<< "$after")" != "$(grep '^\./b/render.args ' <<< "$before")" ] ||
  fail "b/render.args kept its time after its line changed"
[ "$(cat "$out"/b/rig/images/*.png | md5sum)" != "$md5_b" ] || fail "b's images did not change with its seed"
grep -q -- '--seed 23' "$out/b/render.args" && grep -q '"seed": 23' "$out/b/rig/manifest.json" ||
  fail "b's rendering does not carry the edited options"
echo "batch incremental: unchanged scenes are not redone, an edited line redoes its scene only" >&2
