#!/usr/bin/env bash
# What accuracy costs in time (docs/reports/accuracy.md): runs the work-precision grid and writes
# out/work-precision/{report.md,results.csv,results.h5,stability.csv,*.png}.
# usage: scripts/experiments/work-precision.sh [--quick] [--out DIR] [--jobs N] [--fresh]
#   full grid: about 1.7 minutes on 2 cores (1.6 min measured); --quick: the same pipeline in under a minute.
#   The work is scripts/analysis/work_precision.py (its --help lists every option). Environment:
#   CHUTE_BIN, the chute-sim binary (default build/chute-sim, built when missing; a relative path
#   is from the calling directory).
set -euo pipefail
if [ -n "${CHUTE_BIN:-}" ]; then case "$CHUTE_BIN" in /*) ;; *) CHUTE_BIN="$PWD/$CHUTE_BIN" ;; esac; export CHUTE_BIN; fi
cd "$(dirname "$0")/../.."
[ -n "${CHUTE_BIN:-}" ] || { [ -x build/chute-sim ] || bash scripts/build.sh; }
exec /usr/bin/python3 scripts/analysis/work_precision.py "$@"
