#!/usr/bin/env bash
# Kills a running chute-sim with SIGKILL at seeded random moments (0.2-2 s) and counts the files
# h5py cannot read afterwards (docs/robustness.md). usage: scripts/sigkill-loop.sh [KILLS] [FLUSH]
set -uo pipefail
cd "$(dirname "$0")/.."
kills=${1:-40}
flush=${2:-2000}
dir=$(mktemp -d)
bad=0
for k in $(seq 1 "$kills"); do
  delay=$(/usr/bin/python3 -c "import random; random.seed($k); print(round(random.uniform(0.2, 2.0), 2))")
  build/chute-sim run configs/quick-smooth-20.yaml -q -o "$dir/k$k.h5" --set integration.end_time=1000 \
    --set output.flush_interval="$flush" --set output.trajectory_interval=200 > /dev/null 2>&1 &
  pid=$!
  sleep "$delay"
  kill -9 "$pid"
  wait "$pid" 2> /dev/null
  h5clear -s "$dir/k$k.h5" > /dev/null 2>&1
  /usr/bin/python3 -c "
import sys, h5py, numpy as np
with h5py.File('$dir/k$k.h5', 'r') as f:
    v = f['particles/flow/position/value'][()]
    f['observables/energy/total/value'][()]
sys.exit(0 if v.shape[0] >= 1 and np.all(np.isfinite(v)) else 1)" 2> /dev/null || bad=$((bad + 1))
done
rm -rf "$dir"
echo "unreadable after SIGKILL: $bad of $kills (flush every $flush steps)"
