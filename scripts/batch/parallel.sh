#!/usr/bin/env bash
# The batch (scripts/batch/Makefile) through GNU parallel: one `make scene-NAME`
# per scene, spread over the machines given (`:` is this one; others by ssh,
# with the repository, BIN and OUT at the same path on every machine, e.g. NFS),
# then the summary here.
#
# Usage: scripts/batch/parallel.sh [OUT] [SSHLOGIN...]
#   OUT        output folder (default: build/batch)
#   SSHLOGIN   as parallel --sshlogin: `:`, `host`, `user@host`, `4/host` (4 jobs
#              there); default `:` alone
# Environment: SCENES (scripts/batch/scenes.txt), BIN (build/bin), THREADS (1,
#   per scene), JOBS (parallel --jobs per machine; default: its cores / THREADS).
# Exit status: 0 when every scene and the summary ran, else non-zero
#   (the failed scenes are in OUT/parallel.joblog, the summary still written).
set -euo pipefail
out=${1:-$(dirname "$0")/../../build/batch}
[ $# -gt 0 ] && shift
logins=("$@")
[ ${#logins[@]} -gt 0 ] || logins=(:)
source "$(dirname "$0")/common.sh"
command -v parallel > /dev/null || { echo "error: GNU parallel not found (scripts/install-deps)" >&2; exit 1; }
login_args=()
for login in "${logins[@]}"; do login_args+=(--sshlogin "$login"); done
status=0
$make -s list | parallel --will-cite "${login_args[@]}" --jobs "${JOBS:-$(( $(nproc) / threads > 0 ? $(nproc) / threads : 1 ))}" \
  --workdir "$root" --joblog "$out/parallel.joblog" --tag $make scene-{} || status=$?
$make summary
exit $status
