#!/usr/bin/env bash
# chute-sim vs LAMMPS on the paper's smooth-bed chute (issue 6): runs bench/run_bench.py and prints
# its markdown tables (also written, with a CSV and every log, to --out, default /tmp/chute-bench).
#   scripts/benchmark.sh            # full benchmark, about 6 minutes on 2 quiet cores
#   scripts/benchmark.sh --quick    # small workloads, one repetition, under a minute
# From a clean clone: installs chute-sim's dependencies and Debian's lammps package when missing
# (apt-get, as root or with sudo) and builds chute-sim (Release) when build/chute-sim is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
bash scripts/install-deps.sh
if ! command -v lmp > /dev/null; then
  echo "benchmark: installing Debian's lammps package (lmp, with Open MPI)"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get install -y -qq lammps || { $sudo apt-get update -qq && $sudo apt-get install -y -qq lammps; }
fi
if [ ! -x build/chute-sim ]; then
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
fi
# Always make sure the binary is current and Release (a stale or Debug build would skew the numbers).
grep -q "CMAKE_BUILD_TYPE:STRING=Release" build/CMakeCache.txt || {
  echo "benchmark: build/ is not a Release build; reconfiguring it as Release"
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
}
cmake --build build -j "$(nproc)" --target chute-sim > /dev/null
command -v perf > /dev/null || echo "benchmark: perf not found (apt-get install linux-perf): no profile by phase"
exec /usr/bin/python3 bench/run_bench.py "$@"
