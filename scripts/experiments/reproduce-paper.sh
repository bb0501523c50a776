#!/usr/bin/env bash
# Reproduces the figures and claims of T. Poeschel, J. Phys. I France 3 (1993) with chute-sim.
#
# Usage: scripts/experiments/reproduce-paper.sh [--quick] [--fresh] [--out DIR] [--jobs N] [--with-gear]
#                                   [--deadline MINUTES]
#   --quick      2 seeds and short end times (smooth-20 and rough-20 30 s, steady-10 40 s, cheap
#                variants 20 s, dt/4, N = 1000 and gear 8 s), about 30 s on 2 free cores;
#                a smoke test of the pipeline, not a reproduction (no kink before 30 s).
#   --fresh      rerun everything (default: skip runs whose HDF5 has run_status completed or
#                steady_state).
#   --out DIR    output directory (default out/reproduce, git-ignored; --quick: out/reproduce-quick).
#   --jobs N     parallel simulation jobs (default 2).
#   --deadline M launch no new run after M minutes (runs going then finish); the figures and
#                claims then cover what is done, and a later call without --fresh completes the
#                matrix. `touch DIR/STOP` does the same at any time (remove it before the next
#                call; a stale DIR/STOP is reported and removed at start).
#   --with-gear  also run the paper's integrator gear-3/16 at dt = 5e-5 s (its stable step) on
#                the smooth-20 scene, 4 seeds (about 3 min per run or more).
#
# Layout: DIR/runs/<case>/seed<k>.h5, DIR/logs/<case>/seed<k>.{log,wall}, DIR/figures/*.png,
#         DIR/claims.md, DIR/claims.csv, DIR/wall_time.txt, DIR/matrix.tsv.
#
# Run matrix (seeds 1..8, `--set seed=k`):
#   smooth-20        configs/reproduce/smooth-20.yaml (150 s)
#   rough-20         configs/reproduce/rough-20.yaml  (100 s)
#   steady-10        configs/reproduce/steady-10.yaml (300 s; not stopped at the steady state,
#                    so that fig. 17 shows the plateau)
#   smooth-20-N250   --set particles.count=250
#   smooth-20-N1000  --set particles.count=1000
#   smooth-20-R20    --set particles.radius=20
#   smooth-20-clamp  --set effects.clamp_normal_force=true
#   smooth-20-infmass --set bed.effective_mass=infinite_mass
#   smooth-20-dt2.5e-4  --set integration.dt=2.5e-4 with every step-count key scaled by 4
#                    (energy/trajectory/flush/profiles/cluster intervals, clusters.min_steps), so
#                    that all outputs and the 5 s cluster link time stay the same in seconds;
#                    clusters.check_interval = 4 (a check every 1e-3 s, as in the base case) keeps
#                    the per-simulated-second cost of cluster tracking the same.
#   smooth-20-gear   (--with-gear, seeds 1..4) integrator gear-3/16 at dt = 5e-5 s, step keys
#                    scaled by 20, clusters.check_interval = 20.
#
# Environment: CHUTE_BIN, the chute-sim binary (default build/chute-sim, built by scripts/build.sh
# when missing; a relative path is from the calling directory). The runs go through
# scripts/tools/run-one.sh, the figures and claims through scripts/analysis/paper_figures.py and
# paper_claims.py.
set -euo pipefail
if [ -n "${CHUTE_BIN:-}" ]; then case "$CHUTE_BIN" in /*) ;; *) CHUTE_BIN="$PWD/$CHUTE_BIN" ;; esac; export CHUTE_BIN; fi
cd "$(dirname "$0")/../.."
root=$(pwd)
PY=/usr/bin/python3
quick=0; fresh=0; out=""; jobs=2; gear=0
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) quick=1 ;;
    --fresh) fresh=1 ;;
    --out) out="$2"; shift ;;
    --jobs) jobs="$2"; shift ;;
    --with-gear) gear=1 ;;
    --deadline) export CHUTE_BATCH_DEADLINE=$(( $(date +%s) + ${2%.*} * 60 )); shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d'; exit 0 ;;
    *) echo "unknown option: $1" >&2; exit 1 ;;
  esac
  shift
done
[ -n "$out" ] || { [ $quick = 1 ] && out=out/reproduce-quick || out=out/reproduce; }
mkdir -p "$out/runs" "$out/logs" "$out/figures"
out=$(cd "$out" && pwd)
[ -e "$out/STOP" ] && { echo "reproduce-paper: removing stale $out/STOP"; rm -f "$out/STOP"; }

t_start=$(date +%s)
[ -n "${CHUTE_BIN:-}" ] || { [ -x build/chute-sim ] || bash scripts/build.sh; }
[ -x "${CHUTE_BIN:-build/chute-sim}" ] || { echo "reproduce-paper: no chute-sim at ${CHUTE_BIN:-build/chute-sim}" >&2; exit 2; }

S=configs/reproduce/smooth-20.yaml
R=configs/reproduce/rough-20.yaml
T=configs/reproduce/steady-10.yaml
if [ $quick = 1 ]; then
  seeds="1 2"; gear_seeds="1"
  e_s="--set integration.end_time=30"; e_r="--set integration.end_time=30"; e_t="--set integration.end_time=40"
  e_v="--set integration.end_time=20"; e_x="--set integration.end_time=8"
else
  seeds="1 2 3 4 5 6 7 8"; gear_seeds="1 2 3 4"
  e_s=""; e_r=""; e_t=""; e_v=""; e_x=""
fi
scale_steps() {  # step keys of the reproduce scenes (dt = 1e-3 s) times factor $1
  local f=$1 ci=$2
  echo "--set output.energy_interval=$((10*f)) --set output.trajectory_interval=$((500*f))" \
       "--set output.flush_interval=$((10000*f)) --set profiles.interval=$((100*f))" \
       "--set clusters.interval=$((500*f)) --set clusters.min_steps=$((5000*f))" \
       "--set clusters.check_interval=$ci"
}
# case <tab> seeds <tab> scene <tab> extra --set arguments. The task list below reorders
# them into seed rounds; rerunning skips what is done.
{
  printf 'smooth-20\t%s\t%s\t%s\n' "$seeds" $S "$e_s"
  printf 'rough-20\t%s\t%s\t%s\n' "$seeds" $R "$e_r"
  printf 'steady-10\t%s\t%s\t%s\n' "$seeds" $T "$e_t"
  printf 'smooth-20-N250\t%s\t%s\t%s\n' "$seeds" $S "--set particles.count=250 $e_v"
  printf 'smooth-20-clamp\t%s\t%s\t%s\n' "$seeds" $S "--set effects.clamp_normal_force=true $e_v"
  printf 'smooth-20-infmass\t%s\t%s\t%s\n' "$seeds" $S "--set bed.effective_mass=infinite_mass $e_v"
  printf 'smooth-20-R20\t%s\t%s\t%s\n' "$seeds" $S "--set particles.radius=20 $e_v"
  printf 'smooth-20-dt2.5e-4\t%s\t%s\t%s\n' "$seeds" $S "--set integration.dt=2.5e-4 $(scale_steps 4 4) $e_x"
  printf 'smooth-20-N1000\t%s\t%s\t%s\n' "$seeds" $S "--set particles.count=1000 $e_x"
  if [ $gear = 1 ]; then
    printf 'smooth-20-gear\t%s\t%s\t%s\n' "$gear_seeds" $S "--set integration.integrator=gear-3/16 --set integration.dt=5e-5 $(scale_steps 20 20) $e_x"
  fi
} > "$out/matrix.tsv"

status_of() {  # run_status of an HDF5 file (the shared reader), or "missing" / "unreadable"
  [ -f "$1" ] || { echo missing; return; }
  $PY scripts/analysis/chute_data.py status "$1" 2>/dev/null || echo unreadable
}

# Task order: seed rounds (all cheap cases for seed 1, then seed 2, ...), then the expensive
# cases (dt/4, N = 1000, gear) in the same way, so that a batch stopped early has every cheap
# case over the first few seeds.
tasks="$out/tasks.txt"; : > "$tasks.tmp"
nskip=0; ci=0
while IFS=$'\t' read -r name cseeds scene extra; do
  ci=$((ci+1))
  case "$name" in *dt2.5e-4|*N1000|*gear) tier=1 ;; *) tier=0 ;; esac
  for k in $cseeds; do
    h5="$out/runs/$name/seed$k.h5"
    if [ $fresh = 0 ]; then
      st=$(status_of "$h5")
      if [ "$st" = completed ] || [ "$st" = steady_state ]; then nskip=$((nskip+1)); continue; fi
    fi
    printf '%d %03d %03d\t%s\n' $tier $k $ci "$h5 $out/logs/$name/seed$k $scene $extra --set seed=$k" >> "$tasks.tmp"
  done
done < "$out/matrix.tsv"
sort "$tasks.tmp" | cut -f2 > "$tasks"; rm -f "$tasks.tmp"
ntask=$(wc -l < "$tasks")
echo "reproduce-paper: $ntask runs to do, $nskip already done, $jobs parallel jobs, output $out"
if [ "$ntask" -gt 0 ]; then
  # a failing run never stops the batch: the figures and claims still run on what is there
  { xargs -P "$jobs" -L 1 bash scripts/tools/run-one.sh < "$tasks" ||
      echo "reproduce-paper: xargs exit $? (a run script failed; see $out/logs)"; } | tee "$out/batch.log"
fi
t_runs=$(date +%s)

echo "reproduce-paper: figures"
$PY scripts/analysis/paper_figures.py "$out" || echo "paper_figures.py failed (exit $?)" >&2
t_fig=$(date +%s)
{
  echo "total_wall_s=$((t_fig - t_start))"
  echo "runs_wall_s=$((t_runs - t_start))"
  echo "figures_wall_s=$((t_fig - t_runs))"
  nstop=$(grep -c 'skipped (stop file or deadline)' "$out/batch.log" 2>/dev/null || true)
  echo "runs_listed=$ntask runs_already_done=$nskip runs_not_started_stop_or_deadline=${nstop:-0} jobs=$jobs quick=$quick"
  echo "date=$(date -u +%Y-%m-%dT%H:%M:%SZ)"
} > "$out/wall_time.txt"
echo "reproduce-paper: claims"
$PY scripts/analysis/paper_claims.py "$out" || echo "paper_claims.py failed (exit $?)" >&2
t_end=$(date +%s)
[ -f "$out/claims.md" ] && printf "\nTotal wall time of reproduce-paper.sh (runs, figures, claims): %s s.\n" "$((t_end - t_start))" >> "$out/claims.md"
sed -i "s/^total_wall_s=.*/total_wall_s=$((t_end - t_start))/" "$out/wall_time.txt"
echo "reproduce-paper: total wall time $((t_end - t_start)) s (runs $((t_runs - t_start)) s); report $out/claims.md, figures $out/figures"
