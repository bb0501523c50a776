#!/usr/bin/env bash
# The numbers behind docs/model.md, "Time step and stability": the paper's smooth-bed scene
# (400 discs, paper constants, R = 10 m) for 10 s of landing and flow, per integrator, dt and
# normal-force clamp, two runs at a time. A run that trips a guard stops with exit code 3
# (its file says which guard). About 15 s on 2 cores.
# usage: scripts/experiments/stability-scan.sh [OUTDIR]     (then scripts/tools/run_summary.py on the files)
#   Environment: CHUTE_BIN, the chute-sim binary (default build/chute-sim; a relative path is
#   from the calling directory).
set -euo pipefail
if [ -n "${CHUTE_BIN:-}" ]; then case "$CHUTE_BIN" in /*) ;; *) CHUTE_BIN="$PWD/$CHUTE_BIN" ;; esac; fi
cd "$(dirname "$0")/../.."
bin=${CHUTE_BIN:-build/chute-sim}
out=${1:-out/stability-scan}
mkdir -p "$out"
cases=(
  "gear-3/16 0.001 false" "gear-3/16 0.0001 false" "gear-3/16 0.0001 true" "gear-3/16 5e-05 false"
  "gear-3/20 0.0001 false" "gear-3/20 5e-05 false"
  "velocity-verlet 0.001 false" "velocity-verlet 0.001 true" "velocity-verlet 0.0005 false"
  "velocity-verlet 0.0002 false"
  "gear-3/16 5e-05 true" "velocity-verlet 0.0002 true" "velocity-verlet 5e-05 true"
  "verlet-exact-damping 0.001 false" "verlet-exact-damping 0.001 true" "verlet-exact-damping 0.002 false"
  "verlet-exact-damping 0.004 false"
)
run_case() {
  set -- $1
  name="${1//\//_}-dt$2-clamp$3"
  "$bin" run configs/paper-smooth-20.yaml -q --overwrite --set integration.integrator="$1" \
    --set integration.dt="$2" --set effects.clamp_normal_force="$3" --set integration.end_time=10 \
    --set output.energy_interval=1 --set output.trajectory_interval=0 -o "$out/$name.h5" > /dev/null 2>&1 || true
}
export -f run_case
export out bin
printf '%s\n' "${cases[@]}" | xargs -P 2 -I{} bash -c 'run_case "{}"'
/usr/bin/python3 scripts/tools/run_summary.py "$out"/*.h5
