#!/usr/bin/env bash
# Builds LAMMPS for this machine from Debian 12's own source package, the peer a user who cares
# about speed would compile: CMake, -O3 -march=native, only the packages bench/lammps/in.chute
# needs (GRANULAR) plus OPENMP, with MPI so that 2 ranks can be measured as well as 2 threads.
# The source and the build live in a cache folder outside the repository:
#   ${CHUTE_CACHE:-$HOME/.cache/chute-sim}/lammps-native/{src,build,bin/lmp}
# Prints the binary's path on its last line; a second call with the binary present only prints it.
#   bash bench/lammps/build_native.sh
# Needs apt (as root or with sudo): adds a deb-src entry for bookworm when none is present,
# installs the build's needs (cmake, an MPI, dpkg-dev for apt-get source).
set -euo pipefail
cache="${CHUTE_CACHE:-$HOME/.cache/chute-sim}/lammps-native"
bin="$cache/bin/lmp"
if [ -x "$bin" ]; then echo "$bin"; exit 0; fi
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
if ! apt-cache showsrc lammps > /dev/null 2>&1 || ! apt-cache showsrc lammps 2>/dev/null | grep -q '^Package: lammps'; then
  echo "build_native: adding a deb-src entry for Debian 12 (bookworm) main" >&2
  $sudo tee /etc/apt/sources.list.d/chute-sim-debian-src.sources > /dev/null <<'SRC'
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: bookworm
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SRC
  $sudo apt-get update -qq
fi
need=(cmake dpkg-dev libopenmpi-dev openmpi-bin g++ make)
missing=()
for p in "${need[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "build_native: installing ${missing[*]}" >&2
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" > "${TMPDIR:-/tmp}/chute-native-lammps-apt.log" 2>&1 \
    || { echo "build_native: apt-get install failed, see ${TMPDIR:-/tmp}/chute-native-lammps-apt.log" >&2; exit 1; }
fi
mkdir -p "$cache/src"
srcdir=$(find "$cache/src" -maxdepth 1 -type d -name 'lammps-*' | head -1)
if [ -z "$srcdir" ]; then
  echo "build_native: fetching Debian's lammps source package into $cache/src" >&2
  (cd "$cache/src" && apt-get source -qq lammps >&2)
  srcdir=$(find "$cache/src" -maxdepth 1 -type d -name 'lammps-*' | head -1)
fi
[ -f "$srcdir/cmake/CMakeLists.txt" ] || { echo "build_native: no cmake/CMakeLists.txt in $srcdir" >&2; exit 1; }
echo "build_native: configuring $srcdir (Release, -O3 -march=native, GRANULAR, OPENMP, MPI)" >&2
cmake -S "$srcdir/cmake" -B "$cache/build" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_FLAGS_RELEASE="-O3 -march=native -DNDEBUG" -DCMAKE_C_FLAGS_RELEASE="-O3 -march=native -DNDEBUG" \
  -DBUILD_MPI=on -DBUILD_OMP=on -DPKG_GRANULAR=on -DPKG_OPENMP=on \
  -DBUILD_SHARED_LIBS=off -DBUILD_TOOLS=off -DBUILD_DOC=off -DLAMMPS_EXCEPTIONS=off \
  -DWITH_JPEG=off -DWITH_PNG=off -DWITH_FFMPEG=off -DWITH_GZIP=off > "$cache/configure.log" 2>&1 \
  || { echo "build_native: cmake failed, see $cache/configure.log" >&2; exit 1; }
echo "build_native: compiling (about 5 minutes on 2 cores; log $cache/build.log)" >&2
cmake --build "$cache/build" -j "$(nproc)" > "$cache/build.log" 2>&1 \
  || { echo "build_native: build failed, see $cache/build.log" >&2; exit 1; }
mkdir -p "$cache/bin"
cp "$cache/build/lmp" "$bin"
echo "$bin"
