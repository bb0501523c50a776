#!/usr/bin/env bash
# Sweeps the inclination angle for one or more bed types and summarizes the runs.
#
# Usage: scripts/experiments/sweep-angle.sh [--angles "10 15 20 25 30"] [--beds "smooth rough"]
#            [--seeds "1 2"] [--scene configs/reproduce/smooth-20.yaml] [--end-time 60]
#            [--jobs 2] [--out DIR] [--fresh] [--set key=value ...]
#   One run per (bed, angle, seed): the scene with --set bed.type=<bed> chute.angle_deg=<angle>
#   seed=<seed> integration.end_time=<end-time> and any extra --set, written to
#   DIR/runs/<bed>-a<angle>-seed<seed>.h5 (logs in DIR/logs/), at most --jobs at a time.
#   Runs whose file already has status completed or steady_state are skipped unless --fresh.
#   A run that stops with a numerical failure (exit 3, likely at steep angles) keeps its file and
#   status; the summary records it. Then:
#     /usr/bin/python3 scripts/tools/summarize.py DIR/runs/*.h5 -o DIR/summary
#   writes DIR/summary/summary.csv, summary.h5 and velocity_vs_angle.png.
#   Default DIR = out/sweep-angle (git-ignored). The defaults (5 angles x 2 beds x 2 seeds x 60 s,
#   20 runs) take about 70 s on 2 free cores. The runs go through scripts/tools/run-one.sh.
#   Environment: CHUTE_BIN, the chute-sim binary (default build/chute-sim, built by
#   scripts/build.sh when missing; a relative path is from the calling directory).
set -euo pipefail
if [ -n "${CHUTE_BIN:-}" ]; then case "$CHUTE_BIN" in /*) ;; *) CHUTE_BIN="$PWD/$CHUTE_BIN" ;; esac; export CHUTE_BIN; fi
cd "$(dirname "$0")/../.."
PY=/usr/bin/python3
angles="10 15 20 25 30"; beds="smooth rough"; seeds="1 2"
scene=configs/reproduce/smooth-20.yaml; end_time=60; jobs=2; out=out/sweep-angle; fresh=0
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --angles) angles="$2"; shift ;;
    --beds) beds="$2"; shift ;;
    --seeds) seeds="$2"; shift ;;
    --scene) scene="$2"; shift ;;
    --end-time) end_time="$2"; shift ;;
    --jobs) jobs="$2"; shift ;;
    --out) out="$2"; shift ;;
    --fresh) fresh=1 ;;
    --set) extra+=(--set "$2"); shift ;;
    --set=*) extra+=(--set "${1#--set=}") ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d'; exit 0 ;;
    *) echo "unknown option: $1" >&2; exit 1 ;;
  esac
  shift
done
for e in "${extra[@]}"; do case "$e" in *" "*) echo "--set values must not contain spaces: $e" >&2; exit 1 ;; esac; done
t0=$(date +%s)
[ -n "${CHUTE_BIN:-}" ] || { [ -x build/chute-sim ] || bash scripts/build.sh; }
bin=${CHUTE_BIN:-build/chute-sim}
mkdir -p "$out/runs" "$out/logs"
out=$(cd "$out" && pwd)
"$bin" check "$scene" > /dev/null || { echo "invalid scene $scene" >&2; exit 2; }
tasks="$out/tasks.txt"; : > "$tasks"
nskip=0
for bed in $beds; do for a in $angles; do for k in $seeds; do
  name="$bed-a$a-seed$k"; h5="$out/runs/$name.h5"
  if [ $fresh = 0 ] && [ -f "$h5" ]; then
    st=$($PY scripts/analysis/chute_data.py status "$h5" 2>/dev/null || echo unreadable)
    if [ "$st" = completed ] || [ "$st" = steady_state ]; then nskip=$((nskip+1)); continue; fi
  fi
  echo "$h5 $out/logs/$name $scene --set bed.type=$bed --set chute.angle_deg=$a --set seed=$k --set integration.end_time=$end_time ${extra[*]}" >> "$tasks"
done; done; done
sed -i 's/[[:space:]]*$//' "$tasks"   # xargs -L joins a line ending in a blank with the next
echo "sweep-angle: $(wc -l < "$tasks") runs to do, $nskip already done, $jobs parallel jobs, output $out"
[ -s "$tasks" ] && xargs -P "$jobs" -L 1 bash scripts/tools/run-one.sh < "$tasks"
t1=$(date +%s)
shopt -s nullglob
files=("$out"/runs/*.h5)
[ ${#files[@]} -gt 0 ] || { echo "no runs"; exit 1; }
$PY scripts/tools/summarize.py "${files[@]}" -o "$out/summary"
t2=$(date +%s)
echo "runs_wall_s=$((t1 - t0)) total_wall_s=$((t2 - t0))" > "$out/wall_time.txt"
echo "sweep-angle: total wall time $((t2 - t0)) s (runs $((t1 - t0)) s); summary in $out/summary"
