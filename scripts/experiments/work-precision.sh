#!/usr/bin/env bash
# What accuracy costs in time (docs/accuracy.md): runs the work-precision grid and writes
# out/work-precision/{report.md,results.csv,results.h5,stability.csv,*.png}.
# usage: scripts/work-precision.sh [--quick] [--out DIR] [--jobs N]
#   full grid: about 2.5 minutes on 2 cores (2.3 min measured); --quick: the same pipeline in under a minute.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/chute-sim ] || bash scripts/build.sh
exec /usr/bin/python3 scripts/work_precision.py "$@"
