#!/usr/bin/env bash
# Reproduces the figures and claims of T. Poeschel, J. Phys. I France 3 (1993) with chute-sim.
#
# Usage: scripts/experiments/reproduce-paper.sh [--quick] [--fresh] [--out DIR] [--jobs N] [--with-gear]
#                                   [--deadline MINUTES]
#   --quick      2 seeds and short end times (smooth-20 and rough-20 30 s, steady-10 40 s, cheap
#                variants 20 s, dt/4, N = 1000 and gear 8 s), about 30 s on 2 free cores;
#                a smoke test of the pipeline, not a reproduction (no kink before 30 s).
#   --fresh      rerun everything: removes DIR's runs, logs, records and summary first (default:
#                skip complete runs, resume interrupted ones; failed ones are kept).
#   --out DIR    output directory (default out/reproduce, git-ignored; --quick: out/reproduce-quick).
#   --jobs N     parallel simulation jobs (default 2).
#   --deadline M launch no new run after M minutes (runs going then finish); the figures and
#                claims then cover what is done, and a later call without --fresh completes the
#                matrix. `touch DIR/STOP` does the same at any time (remove it before the next
#                call; a stale DIR/STOP is reported and removed at start).
#   --with-gear  also run the paper's integrator gear-3/16 at dt = 5e-5 s (its stable step) on
#                the smooth-20 scene, 4 seeds (about 3 min per run or more).
#
# The matrix is written as a sweep file, DIR/reproduce-sweep.yaml (the gear case in
# DIR/gear/reproduce-gear-sweep.yaml), and run by `scripts/sweep run` (docs/guide/sweeps.md);
# `scripts/sweep submit DIR/reproduce-sweep.yaml --wait` runs the same matrix on Slurm, after
# which this script (without --fresh) only renders the figures and claims.
# Layout: DIR/runs/<case>/seed<k>.h5, DIR/logs/<case>/seed<k>.log, DIR/records/<case>/seed<k>.json,
#         DIR/summary/ (the sweep's summary), DIR/figures/*.png, DIR/claims.md, DIR/claims.csv,
#         DIR/wall_time.txt, DIR/matrix.tsv, DIR/batch.log.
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
# scripts/sweep, the figures and claims through scripts/analysis/paper_figures.py and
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
# --fresh: the sweep's own files go, so that every run starts again
[ $fresh = 0 ] || rm -rf "$out/runs" "$out/logs" "$out/records" "$out/summary" "$out/gear" "$out/tasks.tsv" \
                         "$out/.checked" "$out/sweep.yaml" "$out/sweep.json"
mkdir -p "$out/runs"

t_start=$(date +%s)
[ -n "${CHUTE_BIN:-}" ] || { [ -x build/chute-sim ] || bash scripts/build.sh; }
[ -x "${CHUTE_BIN:-build/chute-sim}" ] || { echo "reproduce-paper: no chute-sim at ${CHUTE_BIN:-build/chute-sim}" >&2; exit 2; }

S=$root/configs/reproduce/smooth-20.yaml
R=$root/configs/reproduce/rough-20.yaml
T=$root/configs/reproduce/steady-10.yaml
if [ $quick = 1 ]; then
  seeds="1 2"; gear_seeds="1"
  e_s=30; e_r=30; e_t=40; e_v=20; e_x=8
else
  seeds="1 2 3 4 5 6 7 8"; gear_seeds="1 2 3 4"
  e_s=""; e_r=""; e_t=""; e_v=""; e_x=""
fi
# One variant of the sweep's case axis: NAME SCENE END_TIME [key: value ...] as YAML lines
variant() {
  local name=$1 scene=$2 end=$3; shift 3
  echo "    $name:"
  echo "      scene: $scene"
  [ -z "$end" ] || echo "      integration.end_time: $end"
  for kv in "$@"; do echo "      $kv"; done
}
scale_steps() {  # step keys of the reproduce scenes (dt = 1e-3 s) times factor $1
  local f=$1 ci=$2
  printf '%s\n' "output.energy_interval: $((10*f))" "output.trajectory_interval: $((500*f))" \
       "output.flush_interval: $((10000*f))" "profiles.interval: $((100*f))" \
       "clusters.interval: $((500*f))" "clusters.min_steps: $((5000*f))" "clusters.check_interval: $ci"
}
yaml_list() { echo "[$(echo "$1" | sed 's/ /, /g')]"; }
# The run matrix as a sweep file (docs/guide/sweeps.md): seeds x cases, seed rounds first (every
# case for seed 1, then seed 2, ...), so that a batch stopped early has every case over the first
# seeds. `scripts/sweep submit DIR/reproduce-sweep.yaml` runs the same matrix on Slurm.
sweep_file="$out/reproduce-sweep.yaml"
{
  echo "# The paper-reproduction matrix, written by scripts/experiments/reproduce-paper.sh (quick=$quick)."
  echo "scene: $S"
  echo "output: $out"
  echo 'name: "{case}/seed{seed}"'
  echo "axes:"
  echo "  seed: $(yaml_list "$seeds")"
  echo "  case:"
  variant smooth-20 $S "$e_s"
  variant rough-20 $R "$e_r"
  variant steady-10 $T "$e_t"
  variant smooth-20-N250 $S "$e_v" "particles.count: 250"
  variant smooth-20-clamp $S "$e_v" "effects.clamp_normal_force: true"
  variant smooth-20-infmass $S "$e_v" "bed.effective_mass: infinite_mass"
  variant smooth-20-R20 $S "$e_v" "particles.radius: 20"
  mapfile -t steps4 < <(scale_steps 4 4)
  variant smooth-20-dt2.5e-4 $S "$e_x" "integration.dt: 2.5e-4" "${steps4[@]}"
  variant smooth-20-N1000 $S "$e_x" "particles.count: 1000"
} > "$sweep_file"
# The integrator case over its own seeds, in its own sweep folder; its runs appear under runs/.
gear_file="$out/gear/reproduce-gear-sweep.yaml"
if [ $gear = 1 ]; then
  mkdir -p "$out/gear"
  mapfile -t steps20 < <(scale_steps 20 20)
  {
    echo "# The integrator case of the paper reproduction, written by scripts/experiments/reproduce-paper.sh."
    echo "scene: $S"
    echo "output: $out/gear"
    echo 'name: "{case}/seed{seed}"'
    echo "axes:"
    echo "  seed: $(yaml_list "$gear_seeds")"
    echo "  case:"
    variant smooth-20-gear $S "$e_x" "integration.integrator: gear-3/16" "integration.dt: 5e-5" "${steps20[@]}"
  } > "$gear_file"
  ln -sfn ../gear/runs/smooth-20-gear "$out/runs/smooth-20-gear"
fi
# case <tab> seeds: the planned matrix, read by paper_claims.py to name runs that are missing
{
  for c in smooth-20 rough-20 steady-10 smooth-20-N250 smooth-20-clamp smooth-20-infmass smooth-20-R20 \
           smooth-20-dt2.5e-4 smooth-20-N1000; do printf '%s\t%s\n' "$c" "$seeds"; done
  [ $gear = 0 ] || printf 'smooth-20-gear\t%s\n' "$gear_seeds"
} > "$out/matrix.tsv"

# The runs: scripts/sweep run skips complete runs, resumes interrupted ones, and lists the
# failed ones (a failing run never stops the batch: the figures and claims run on what is there).
: > "$out/batch.log"
for f in "$sweep_file" $([ $gear = 1 ] && echo "$gear_file"); do
  $PY scripts/sweep run "$f" --jobs "$jobs" 2>&1 | tee -a "$out/batch.log" ||
    echo "reproduce-paper: scripts/sweep run $f: exit ${PIPESTATUS[0]} (see its summary and $out/logs)" | tee -a "$out/batch.log"
done
ntask=$(grep -o '^sweep: [0-9]* tasks to run' "$out/batch.log" | awk '{s += $2} END {print s + 0}')
nskip=$(grep -o 'tasks to run, [0-9]* complete' "$out/batch.log" | awk '{s += $4} END {print s + 0}')
t_runs=$(date +%s)

echo "reproduce-paper: figures"
$PY scripts/analysis/paper_figures.py "$out" || echo "paper_figures.py failed (exit $?)" >&2
t_fig=$(date +%s)
{
  echo "total_wall_s=$((t_fig - t_start))"
  echo "runs_wall_s=$((t_runs - t_start))"
  echo "figures_wall_s=$((t_fig - t_runs))"
  nstop=$(grep -c 'not started (stop file' "$out/batch.log" 2>/dev/null || true)
  echo "runs_listed=$ntask runs_already_done=$nskip runs_not_started_stop_or_deadline=${nstop:-0} jobs=$jobs quick=$quick"
  echo "date=$(date -u +%Y-%m-%dT%H:%M:%SZ)"
} > "$out/wall_time.txt"
echo "reproduce-paper: claims"
$PY scripts/analysis/paper_claims.py "$out" || echo "paper_claims.py failed (exit $?)" >&2
t_end=$(date +%s)
[ -f "$out/claims.md" ] && printf "\nTotal wall time of reproduce-paper.sh (runs, figures, claims): %s s.\n" "$((t_end - t_start))" >> "$out/claims.md"
sed -i "s/^total_wall_s=.*/total_wall_s=$((t_end - t_start))/" "$out/wall_time.txt"
echo "reproduce-paper: total wall time $((t_end - t_start)) s (runs $((t_runs - t_start)) s); report $out/claims.md, figures $out/figures"
