#!/usr/bin/env bash
# Configures and builds chute-sim (Release) in build/.
#   bash scripts/build.sh [cmake args]            # the binary and the test suite
#   bash scripts/build.sh --binary [cmake args]   # the binary only (what a run needs)
set -euo pipefail
cd "$(dirname "$0")/.."
target=()
if [ "${1:-}" = "--binary" ]; then
  target=(--target chute-sim)
  shift
fi
mkdir -p build
log=build/build.log
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@" > "$log" 2>&1 || { cat "$log"; exit 1; }
cmake --build build -j "$(nproc)" "${target[@]}" >> "$log" 2>&1 || { tail -50 "$log"; exit 1; }
echo "build: build/chute-sim"
