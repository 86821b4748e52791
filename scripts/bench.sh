#!/usr/bin/env bash
# Runs every benchmark binary in BUILD/bench, writing a table per binary to
# stdout. Usage: scripts/bench.sh [BUILD]
set -euo pipefail
build=${1:-build}
shopt -s nullglob
benches=("$build"/bench/*)
[ ${#benches[@]} -gt 0 ] || { echo "error: no benchmarks in $build/bench" >&2; exit 1; }
for b in "${benches[@]}"; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  "$b" --benchmark_min_time=0.2
done
