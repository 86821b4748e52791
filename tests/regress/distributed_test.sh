#!/usr/bin/env bash
# ctest Regress.DistributedBatch (label `distributed`): the batch of
# scripts/batch/tiny.txt three ways, `make -j`, a Slurm job array on a
# single-node Slurm started here (munged, slurmctld and slurmd on this host,
# private config, sockets and ports, stopped on exit) and GNU parallel with
# `--sshlogin :`; their merged summaries must agree on every reproducible
# column (summary.py --reproducible: COLMAP's figures vary from run to run),
# every row must be ok, and the three renderings must be byte-identical.
# make -j run a second time with nothing changed must redo and rewrite nothing.
# Needs root and slurm-wlm, munge, parallel (scripts/install-deps); without
# them it fails, never skips.
#
# Usage: tests/regress/distributed_test.sh SOURCE_DIR BIN_DIR
set -euo pipefail
root=$(cd "$1" && pwd)
bin=$(cd "$2" && pwd)
fail() { echo "FAIL: $*" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || fail "needs root to start munged, slurmctld and slurmd (run as root, e.g. in CI)"
for c in munged slurmctld slurmd sbatch sinfo parallel colmap python3; do
  command -v "$c" > /dev/null || fail "$c not installed (scripts/install-deps installs slurm-wlm, munge, parallel)"
done
work=$(mktemp -d /tmp/mvg-distributed.XXXXXX)
chmod 755 "$work"
cleanup() {
  for daemon in slurmd slurmctld munged; do
    [ -f "$work/$daemon.pid" ] && kill "$(cat "$work/$daemon.pid")" 2> /dev/null || true
  done
  sleep 1
  rm -rf "$work"
}
trap cleanup EXIT
export SCENES=$root/scripts/batch/tiny.txt BIN=$bin THREADS=1
batch="make -s -f $root/scripts/batch/Makefile SCENES=$SCENES BIN=$bin THREADS=1"

echo "[1/4] make -j2" >&2
$batch -j2 OUT="$work/make" > /dev/null
# Run again with nothing changed: no scene is redone, no file rewritten.
stamps() { (cd "$work/make" && find . -type f -printf '%p %T@\n' | sort); }
before=$(stamps)
sleep 1.1
again=$($batch -j2 OUT="$work/make" 2>&1) || fail "make -j2 run again failed: $again"
! grep -q 'batch: .* done\|mvg-render\|colmap-regress' <<< "$again" || fail "nothing changed but make redid: $again"
[ "$(stamps)" = "$before" ] || fail "nothing changed but make rewrote: $(diff <(echo "$before") <(stamps))"

echo "[2/4] Slurm: munged, slurmctld, slurmd on $(hostname -s); sbatch --array" >&2
dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 2> /dev/null
chmod 400 "$work/munge.key"
munged -f --socket="$work/munge.sock" --key-file="$work/munge.key" --log-file="$work/munged.log" \
  --pid-file="$work/munged.pid" --seed-file="$work/munged.seed" || fail "munged did not start: $(tail -3 "$work/munged.log")"
read -r ctld_port d_port < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("", 0))
print(*[x.getsockname()[1] for x in s])')
host=$(hostname -s)
mkdir -p "$work/state" "$work/spool"
cat > "$work/slurm.conf" <<CONF
ClusterName=mvgtest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
AuthType=auth/munge
AuthInfo=socket=$work/munge.sock
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=mvg Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
slurmctld -f "$SLURM_CONF" || fail "slurmctld did not start: $(tail -3 "$work/slurmctld.log")"
slurmd -f "$SLURM_CONF" || fail "slurmd did not start: $(tail -3 "$work/slurmd.log")"
for _ in $(seq 1 30); do
  sinfo -h -o %t 2> /dev/null | grep -q idle && break
  sleep 1
done
sinfo -h -o %t | grep -q idle || fail "the Slurm node did not come up: $(sinfo 2>&1; tail -3 "$work/slurmd.log")"
WAIT=1 bash "$root/scripts/batch/slurm.sh" "$work/slurm" > /dev/null ||
  fail "the Slurm batch failed: $(tail -20 "$work"/slurm/slurm/*.log)"
n=$(wc -l < "$work/slurm/slurm/scenes.list")
[ "$(ls "$work"/slurm/slurm/*_*.log | wc -l)" -eq "$n" ] || fail "expected $n array task logs in $work/slurm/slurm"

echo "[3/4] GNU parallel --sshlogin :" >&2
bash "$root/scripts/batch/parallel.sh" "$work/parallel" : > /dev/null || fail "the GNU parallel batch failed"

echo "[4/4] compare the summaries" >&2
for way in make slurm parallel; do
  [ -f "$work/$way/summary.json" ] || fail "$way: no summary.json"
  python3 "$root/scripts/batch/summary.py" --reproducible "$work/$way/summary.json" > "$work/$way.reproducible.json"
  (cd "$work/$way" && find . -path '*/rig/images/*' -type f | sort | xargs md5sum) > "$work/$way.images.md5"
done
python3 - "$work/make.reproducible.json" <<'PY' || fail "make -j's summary has rows that are not ok"
import json, sys
rows = json.load(open(sys.argv[1]))
bad = [r for r in rows if r["status"] != "ok" or r["registered"] is None]
for r in bad:
    print("  %s %s: %s" % (r["scene"], r["pipeline"], r["status"]), file=sys.stderr)
sys.exit(1 if bad or len(rows) < 4 else 0)
PY
for way in slurm parallel; do
  diff "$work/make.reproducible.json" "$work/$way.reproducible.json" > /dev/null ||
    fail "$way's merged summary differs from make -j's: $(diff "$work/make.reproducible.json" "$work/$way.reproducible.json")"
  diff -q "$work/make.images.md5" "$work/$way.images.md5" > /dev/null || fail "$way rendered different images"
done
echo "distributed batch: make -j, Slurm ($n array tasks) and GNU parallel agree on $(grep -c '"scene"' "$work/make.reproducible.json") rows" >&2
cat "$work/make/summary.md"
