#!/usr/bin/env bash
# One chute-sim run for the batch scripts (scripts/experiments/reproduce-paper.sh, sweep-angle.sh).
# Usage: scripts/tools/run-one.sh OUT.h5 LOGBASE SCENE.yaml [--set key=value ...]
#   Runs `$CHUTE_BIN run SCENE -o OUT.h5 --overwrite -q [--set ...]` (CHUTE_BIN: default this
#   checkout's build/chute-sim; a relative path is from the calling directory, as are OUT.h5,
#   LOGBASE and SCENE), writes stdout and stderr to LOGBASE.log and
#   "wall_s=<seconds> rc=<exit code>" to LOGBASE.wall.
#   Always exits 0 so that one failed run (exit 3, numerical failure) does not stop the batch;
#   the run's status is in the HDF5 file (/parameters/run_status) and in LOGBASE.wall.
#   Stopping a batch gracefully: the run is skipped (nothing written) when the environment
#   variable CHUTE_BATCH_DEADLINE (epoch seconds) has passed, or when a file named STOP exists
#   in the directory of OUT.h5 or one or two levels above it (e.g. `touch out/reproduce/STOP`);
#   runs already going finish, and the batch script goes on to its figures and summaries.
set -uo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"   # the repository (this script is in scripts/tools/)
out="$1"; logbase="$2"; scene="$3"; shift 3
bin="${CHUTE_BIN:-$here/build/chute-sim}"
d1=$(dirname "$out"); d2=$(dirname "$d1"); d3=$(dirname "$d2")
if [ -e "$d1/STOP" ] || [ -e "$d2/STOP" ] || [ -e "$d3/STOP" ] ||
   { [ -n "${CHUTE_BATCH_DEADLINE:-}" ] && [ "$(date +%s)" -ge "$CHUTE_BATCH_DEADLINE" ]; }; then
  echo "[$(date +%H:%M:%S)] skipped (stop file or deadline) $out"
  exit 0
fi
for _ in 1 2 3 4 5 6 7 8 9 10; do [ -x "$bin" ] && break; sleep 30; done   # relinking
mkdir -p "$(dirname "$out")" "$(dirname "$logbase")"
t0=$(date +%s.%N)
"$bin" run "$scene" -o "$out" --overwrite -q "$@" > "$logbase.log" 2>&1
rc=$?
t1=$(date +%s.%N)
wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.2f", b-a}')
echo "wall_s=$wall rc=$rc" > "$logbase.wall"
echo "[$(date +%H:%M:%S)] rc=$rc ${wall}s $out" 
exit 0
