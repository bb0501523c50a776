#!/usr/bin/env bash
# Fuzzes the scene loader with libFuzzer (Debian's clang 14, ASan + UBSan) for SECONDS of CPU
# on one core (default 300), then prints what it found.
#
#   bash scripts/tools/fuzz.sh [SECONDS]
#
# Installs clang and libclang-rt-14-dev from Debian if missing, builds tests/fuzz/scene_loader_fuzz.cpp
# into build-fuzz/ (CMake option CHUTE_FUZZ, only the fuzz target), seeds build-fuzz/corpus from
# configs/*.yaml and tests/fuzz/seeds/, uses the dictionary tests/fuzz/scene.dict, and runs. The corpus is
# kept between runs. Findings (crash-*, timeout-*, oom-*, leak-*) land in build-fuzz/findings/;
# minimise one with
#   build-fuzz/tests/fuzz/scene_loader_fuzz -minimize_crash=1 -runs=10000 build-fuzz/findings/crash-...
# and turn it into a case in tests/fuzz/test_scene_fuzz_regressions.cpp.
# Exit status: 0 when the run found nothing, 1 when it left findings, 2 on set-up failure.
set -euo pipefail
cd "$(dirname "$0")/../.."   # the repository (this script is in scripts/tools/)

seconds="${1:-300}"
build=build-fuzz
jobs_flag="-j1"   # one core: the other one is for whoever else uses the machine

# --- what is missing (Debian packages only) ---------------------------------------------------
bash scripts/install-deps.sh >/dev/null
need=()
command -v clang++ >/dev/null 2>&1 || need+=(clang)
if ! ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; then
  need+=(libclang-rt-14-dev)
fi
if [ ${#need[@]} -gt 0 ]; then
  echo "fuzz: installing ${need[*]}"
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${need[@]}"
fi

# --- build ------------------------------------------------------------------------------------
cmake -S . -B "$build" -DCHUTE_FUZZ=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ >"$build.cmake.log" 2>&1 ||
  { cat "$build.cmake.log"; echo "fuzz: cmake failed"; exit 2; }
rm -f "$build.cmake.log"
cmake --build "$build" --target scene_loader_fuzz "$jobs_flag" || { echo "fuzz: build failed"; exit 2; }
fuzzer="$build/tests/fuzz/scene_loader_fuzz"

# --- corpus -----------------------------------------------------------------------------------
mkdir -p "$build/corpus" "$build/findings"
cp -n configs/*.yaml tests/fuzz/seeds/*.yaml "$build/corpus/" 2>/dev/null || true

# --- run --------------------------------------------------------------------------------------
# -max_len: scenes are small; the 1 MiB limit itself is covered by the regression tests.
# -timeout: a scene that takes 5 s to load is a hang. -rss_limit_mb: a memory blow-up.
log="$build/fuzz.log"
echo "fuzz: running $fuzzer for $seconds s (log: $log)"
set +e
ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  "$fuzzer" "$build/corpus" \
  -dict=tests/fuzz/scene.dict -max_len=8192 -timeout=5 -rss_limit_mb=2048 \
  -max_total_time="$seconds" -print_final_stats=1 -artifact_prefix="$build/findings/" \
  >"$log" 2>&1
status=$?
set -e

# --- report -----------------------------------------------------------------------------------
grep -E '^(stat::|#[0-9]+ +DONE)' "$log" || tail -5 "$log"
findings=$(find "$build/findings" -type f | sort)
if [ -z "$findings" ] && [ "$status" -eq 0 ]; then
  echo "fuzz: no findings in $seconds s; corpus: $(ls "$build/corpus" | wc -l) inputs"
  exit 0
fi
echo "fuzz: libFuzzer exited with status $status; findings:"
for f in $findings; do echo "  $f ($(stat -c %s "$f") bytes)"; done
grep -E -A12 '^(==[0-9]+==ERROR|SUMMARY|.*runtime error|unexpected exception|resolved YAML)' "$log" | head -60 || true
exit 1
