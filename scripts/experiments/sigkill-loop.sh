#!/usr/bin/env bash
# Kills a running chute-sim with SIGKILL at seeded random moments (0.2-2 s) and counts the files
# h5py cannot read afterwards (docs/reports/robustness.md). usage: scripts/experiments/sigkill-loop.sh [KILLS] [FLUSH]
# A file counts as readable when the shared reader (scripts/analysis/chute_data.py) opens it and
# its trajectory (all frames finite) and total energy can be read. A kill before the file has
# its name (its header is written under a hidden name first) or before its first frame is
# counted apart: nothing was lost there, nothing had been written yet.
# Environment: CHUTE_BIN, the chute-sim binary (default build/chute-sim; a relative path is
# from the calling directory).
set -uo pipefail
if [ -n "${CHUTE_BIN:-}" ]; then case "$CHUTE_BIN" in /*) ;; *) CHUTE_BIN="$PWD/$CHUTE_BIN" ;; esac; fi
cd "$(dirname "$0")/../.."
bin=${CHUTE_BIN:-build/chute-sim}
kills=${1:-40}
flush=${2:-2000}
dir=$(mktemp -d)
bad=0
early=0
for k in $(seq 1 "$kills"); do
  delay=$(/usr/bin/python3 -c "import random; random.seed($k); print(round(random.uniform(0.2, 2.0), 2))")
  "$bin" run configs/quick-smooth-20.yaml -q -o "$dir/k$k.h5" --set integration.end_time=1000 \
    --set output.flush_interval="$flush" --set output.trajectory_interval=200 > /dev/null 2>&1 &
  pid=$!
  sleep "$delay"
  kill -9 "$pid"
  wait "$pid" 2> /dev/null
  if [ ! -e "$dir/k$k.h5" ]; then early=$((early + 1)); continue; fi
  /usr/bin/python3 -c "
import sys, numpy as np
sys.path.insert(0, 'scripts/analysis')
import chute_data as cd
r = cd.Run(sys.argv[1])
v = r.trajectory('position')
if v.shape[0] == 0 and r.status == 'running':
    sys.exit(2)  # killed before its first frame
sys.exit(0 if 'total' in r.energy and v.shape[0] >= 1 and np.all(np.isfinite(v)) else 1)" "$dir/k$k.h5" 2> /dev/null
  case $? in 0) ;; 2) early=$((early + 1)) ;; *) bad=$((bad + 1)) ;; esac
done
rm -rf "$dir"
echo "unreadable after SIGKILL: $bad of $kills (flush every $flush steps); killed before the first frame: $early"
