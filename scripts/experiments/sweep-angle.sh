#!/usr/bin/env bash
# The paper's angle sweep (docs/reports/paper-reproduction.md): a thin wrapper of
#   scripts/sweep run configs/sweeps/paper-angle.yaml
# Usage: scripts/experiments/sweep-angle.sh [--slurm] [--jobs N] [--out DIR] [--rerun-failed]
#   Every other option goes to `scripts/sweep run` (scripts/sweep run --help). The sweep file names the
#   scene (configs/reproduce/smooth-20.yaml), the axes (smooth and rough bed, 10 to 30 degrees,
#   seeds 1 and 2, 60 s each: 20 runs) and the output folder, out/sweeps/paper-angle/: runs/,
#   logs/, records/ and summary/ (summary.csv, summary.units.csv, summary.h5,
#   velocity_vs_angle.png). Complete runs are skipped and interrupted ones resumed on the next
#   call. --slurm: the same sweep on Slurm, as a job array, waiting for its summary (every
#   further option goes to `scripts/sweep submit`).
#   Other angles, beds, seeds or scenes: a copy of the sweep file (docs/guide/sweeps.md).
#   Exit 0 when every run completed, 3 when any failed (they are listed with their logs).
#   Environment: CHUTE_BIN, the chute-sim binary (default build/chute-sim, built by
#   scripts/build.sh when missing; a relative path is from the calling directory).
set -euo pipefail
if [ -n "${CHUTE_BIN:-}" ]; then case "$CHUTE_BIN" in /*) ;; *) CHUTE_BIN="$PWD/$CHUTE_BIN" ;; esac; export CHUTE_BIN; fi
case "${1:-}" in -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d'; exit 0 ;; esac
cd "$(dirname "$0")/../.."
[ -n "${CHUTE_BIN:-}" ] || { [ -x build/chute-sim ] || bash scripts/build.sh; }
if [ "${1:-}" = "--slurm" ]; then
  shift
  exec /usr/bin/python3 scripts/sweep submit configs/sweeps/paper-angle.yaml --wait "$@"
fi
exec /usr/bin/python3 scripts/sweep run configs/sweeps/paper-angle.yaml "$@"
