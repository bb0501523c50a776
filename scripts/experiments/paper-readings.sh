#!/usr/bin/env bash
# Which reading of Pöschel (1993) reproduces it, in one command: the readings sweep
# (configs/sweeps/paper-readings.yaml: 28 readings x 3 cases x 8 seeds), the numerical-heating
# runs (configs/sweeps/numerical-heating.yaml: 10 integrator settings x 2 seeds), every reading
# scored against the paper's 12 claims (scripts/analysis/paper_claims.py --readings), the paper's
# figures 3-17 for the literal reading and for the best one (scripts/analysis/paper_figures.py),
# and docs/reports/paper-readings-results.md with docs/figures/readings/ (readings_report.py).
#
# Usage: bash scripts/experiments/paper-readings.sh [--fresh] [--jobs N] [--deadline MINUTES]
#   --fresh       start both sweeps over (default: keep complete runs, resume interrupted ones)
#   --jobs N      runs at a time (default 2)
#   --deadline M  start no new run after M minutes; the table then covers the runs done, and a
#                 later call completes them
# Outputs: out/readings/ (runs/<reading>/<case>/seed<k>.h5, readings.md, readings.csv,
# readings_seeds.csv, views/<reading>/figures/, heating/), and the docs files above.
# Environment: CHUTE_BIN, the chute-sim binary (default build/chute-sim, built when missing).
set -euo pipefail
if [ -n "${CHUTE_BIN:-}" ]; then case "$CHUTE_BIN" in /*) ;; *) CHUTE_BIN="$PWD/$CHUTE_BIN" ;; esac; export CHUTE_BIN; fi
cd "$(dirname "$0")/../.."
PY=/usr/bin/python3
fresh=0; jobs=2
while [ $# -gt 0 ]; do
  case "$1" in
    --fresh) fresh=1 ;;
    --jobs) jobs="$2"; shift ;;
    --deadline) export CHUTE_BATCH_DEADLINE=$(( $(date +%s) + ${2%.*} * 60 )); shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d'; exit 0 ;;
    *) echo "paper-readings: unknown option: $1" >&2; exit 1 ;;
  esac
  shift
done
out=out/readings
[ $fresh = 0 ] || rm -rf "$out"
[ -n "${CHUTE_BIN:-}" ] || { [ -x build/chute-sim ] || bash scripts/build.sh; }
start=$(date +%s)
# A failing run never stops the batch: the claims count it as the data it left.
$PY scripts/sweep run configs/sweeps/paper-readings.yaml --jobs "$jobs" ||
  echo "paper-readings: the readings sweep ended with exit $? (see $out/summary and $out/logs)"
$PY scripts/sweep run configs/sweeps/numerical-heating.yaml --jobs "$jobs" ||
  echo "paper-readings: the heating sweep ended with exit $? (see $out/heating/logs)"
runs_done=$(date +%s)
$PY scripts/analysis/paper_claims.py --readings "$out"
best=$(sed -n 1p "$out/readings_ranked.txt")
for reading in written "$best"; do
  view="$out/views/$reading"
  mkdir -p "$view"
  ln -sfn "../../runs/$reading" "$view/runs"
  $PY scripts/analysis/paper_figures.py "$view" > "$view/figures.log" 2>&1 ||
    echo "paper-readings: paper_figures.py failed for $reading (see $view/figures.log)"
done
$PY scripts/analysis/numerical_heating.py "$out/heating" "$out"
end=$(date +%s)
$PY scripts/analysis/readings_report.py "$out" --best "$best" --runs-seconds $((runs_done - start)) \
  --total-seconds $((end - start)) --command "bash scripts/experiments/paper-readings.sh"
echo "paper-readings: $((end - start)) s (runs $((runs_done - start)) s); best reading $best"
