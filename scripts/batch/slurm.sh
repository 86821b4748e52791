#!/usr/bin/env bash
# The batch (scripts/batch/Makefile) as a Slurm job array: one array task per
# scene runs `make scene-NAME` on whichever node Slurm gives it, then one job
# (after every task, failed or not) writes the summary. Needs the repository,
# BIN and OUT on a file system every node mounts at the same path.
#
# Usage: scripts/batch/slurm.sh [OUT] [SBATCH_OPTION...]
#   OUT             absolute or relative output folder (default: build/batch)
#   SBATCH_OPTION   passed to both sbatch calls (e.g. --partition=cpu)
# Environment: SCENES (scripts/batch/scenes.txt), BIN (build/bin), THREADS
#   (1: per task, also its --cpus-per-task), WAIT=1 to return only when the
#   summary is written (sbatch --wait; exit status of the summary job).
# Prints the two job ids; task logs go to OUT/slurm/.
set -euo pipefail
out=${1:-$(dirname "$0")/../../build/batch}
[ $# -gt 0 ] && shift
source "$(dirname "$0")/common.sh"
mkdir -p "$out/slurm"
command -v sbatch > /dev/null || { echo "error: sbatch not found (Debian: slurm-wlm, scripts/install-deps)" >&2; exit 1; }
$make -s list > "$out/slurm/scenes.list"
n=$(wc -l < "$out/slurm/scenes.list")
[ "$n" -gt 0 ] || { echo "error: $scenes: no scenes" >&2; exit 1; }
array=$(sbatch --parsable --job-name=mvg-batch --array=0-$((n - 1)) --cpus-per-task="$threads" \
  --output="$out/slurm/%A_%a.log" "$@" \
  --wrap "name=\$(sed -n \"\$((SLURM_ARRAY_TASK_ID + 1))p\" $out/slurm/scenes.list) && $make scene-\$name")
echo "slurm: array job $array, $n scenes" >&2
wait_flag=()
[ "${WAIT:-0}" = 1 ] && wait_flag=(--wait)
summary=$(sbatch --parsable --job-name=mvg-batch-summary --dependency=afterany:"$array" \
  --output="$out/slurm/summary.log" "${wait_flag[@]}" "$@" --wrap "$make summary")
echo "slurm: summary job $summary -> $out/summary.md" >&2
echo "$array $summary"
