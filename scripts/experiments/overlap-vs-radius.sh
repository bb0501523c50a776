#!/usr/bin/env bash
# The numbers behind the default R (docs/model.md, "Choice of R"): the paper's smooth-bed
# scene for 12 s (landing and the start of the flow) at R = 1, 5, 10, 20 m, two runs at a time.
# usage: scripts/experiments/overlap-vs-radius.sh [OUTDIR]     (about 10 s on 2 cores)
#   Environment: CHUTE_BIN, the chute-sim binary (default build/chute-sim; a relative path is
#   from the calling directory). The table is scripts/analysis/overlap_stats.py's.
set -euo pipefail
if [ -n "${CHUTE_BIN:-}" ]; then case "$CHUTE_BIN" in /*) ;; *) CHUTE_BIN="$PWD/$CHUTE_BIN" ;; esac; fi
cd "$(dirname "$0")/../.."
bin=${CHUTE_BIN:-build/chute-sim}
out=${1:-out/overlap-vs-radius}
mkdir -p "$out"
printf '%s\n' 1 5 10 20 | xargs -P 2 -I{} "$bin" run configs/paper-smooth-20.yaml -q --overwrite \
  --set particles.radius={} --set integration.end_time=12 --set output.trajectory_interval=2000 \
  -o "$out/R{}.h5" > /dev/null || true   # R = 1 m stops on the overlap guard: that is the point
/usr/bin/python3 scripts/analysis/overlap_stats.py "$out"/R1.h5 "$out"/R5.h5 "$out"/R10.h5 "$out"/R20.h5
