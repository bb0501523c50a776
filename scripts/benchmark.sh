#!/usr/bin/env bash
# chute-sim against LAMMPS on the paper's smooth-bed chute, what two cores give, what a given
# accuracy costs in each code, and the contact-onset scan: runs bench/run_bench.py and prints its
# markdown report (also written, with a CSV and every log, to --out, default /tmp/chute-bench);
# the plots go to docs/figures/benchmark (--figures DIR elsewhere).
#   scripts/benchmark.sh            # full benchmark, about 25 minutes on 2 quiet cores
#   scripts/benchmark.sh --quick    # small workloads, one repetition, a few minutes
#   scripts/benchmark.sh --only accuracy,onset   # sections alone (--help lists them)
# From a clean clone: installs chute-sim's dependencies and Debian's lammps package when missing
# (apt-get, as root or with sudo), builds LAMMPS for this machine from Debian's source package
# into ~/.cache/chute-sim (bench/lammps/build_native.sh, about 5 minutes once; NATIVE_LAMMPS=0
# skips it and the native columns), and builds chute-sim (Release) when build/chute-sim is missing.
# Environment: CHUTE_BIN, a chute-sim binary to measure instead of build/chute-sim (then nothing
# is built; it should be a Release build; a relative path is from the calling directory).
set -euo pipefail
case "${1:-}" in -h|--help) exec /usr/bin/python3 "$(dirname "$0")/../bench/run_bench.py" --help ;; esac
if [ -n "${CHUTE_BIN:-}" ]; then case "$CHUTE_BIN" in /*) ;; *) CHUTE_BIN="$PWD/$CHUTE_BIN" ;; esac; export CHUTE_BIN; fi
cd "$(dirname "$0")/.."
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
bash scripts/install-deps.sh
if ! command -v lmp > /dev/null; then
  echo "benchmark: installing Debian's lammps package (lmp, with Open MPI)"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get install -y -qq lammps || { $sudo apt-get update -qq && $sudo apt-get install -y -qq lammps; }
fi
if [ "${NATIVE_LAMMPS:-1}" != 0 ] && [ -z "${LMP_NATIVE:-}" ]; then
  LMP_NATIVE=$(bash bench/lammps/build_native.sh | tail -1)
  export LMP_NATIVE
fi
if [ -n "${CHUTE_BIN:-}" ]; then
  [ -x "$CHUTE_BIN" ] || { echo "benchmark: CHUTE_BIN=$CHUTE_BIN is not an executable" >&2; exit 2; }
  echo "benchmark: measuring CHUTE_BIN=$CHUTE_BIN (not built here)"
else
  if [ ! -x build/chute-sim ]; then
    cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
  fi
  # Always make sure the binary is current and Release (a stale or Debug build would skew the numbers).
  grep -q "CMAKE_BUILD_TYPE:STRING=Release" build/CMakeCache.txt || {
    echo "benchmark: build/ is not a Release build; reconfiguring it as Release"
    cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > /dev/null
  }
  cmake --build build -j "$(nproc)" --target chute-sim > /dev/null
fi
command -v perf > /dev/null || echo "benchmark: perf not found (apt-get install linux-perf): no profile by phase"
exec /usr/bin/python3 bench/run_bench.py --figures docs/figures/benchmark "$@"
