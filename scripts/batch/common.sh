# Sourced by slurm.sh and parallel.sh after `out` is set: absolute paths for
# everything the jobs see (they may run on other machines, in other folders),
# and the make command line that runs one scene there.
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
mkdir -p "$out"
out=$(cd "$out" && pwd)
scenes_file=${SCENES:-$root/scripts/batch/scenes.txt}
[ -f "$scenes_file" ] || { echo "error: SCENES=$scenes_file: no such file" >&2; exit 1; }
scenes=$(cd "$(dirname "$scenes_file")" && pwd)/$(basename "$scenes_file")
bin=$(cd "${BIN:-$root/build/bin}" && pwd)
threads=${THREADS:-1}
make="make -f $root/scripts/batch/Makefile SCENES=$scenes OUT=$out BIN=$bin THREADS=$threads"
