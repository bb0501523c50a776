#!/usr/bin/env bash
# Installs, from Debian 12's packages, whatever chute-sim needs and this machine lacks.
# Nothing is downloaded from anywhere else and nothing is vendored.
#   bash scripts/install-deps.sh --main       # the build and a run read back with h5dump / h5py
#   bash scripts/install-deps.sh              # and what the tests and the tools need
#   bash scripts/install-deps.sh --paraview   # and ParaView, for its check in the slow label
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libhdf5-dev hdf5-tools libyaml-cpp-dev libcli11-dev
  catch2                                          # a header: CMake configures the test suite beside the binary
  python3-h5py python3-numpy                      # reading a run; they serve /usr/bin/python3
)
if [ "${1:-}" != "--main" ]; then
  packages+=(
    python3-matplotlib                            # plots of the analysis scripts and the summaries
    python3-scipy                                 # the rheology report's fits (scripts/analysis/rheology.py)
    python3-yaml parallel                         # scripts/sweep: the sweep file, the local runner (GNU parallel)
    slurm-wlm munge                               # the slurm label: a single-node cluster started by the test
    python3-xdmf python3-ase ffmpeg               # viewing a run: libxdmf3 and ASE read the exports back in
                                                  # tests/system/test_export.cpp, ffmpeg encodes scripts/tools/render's movies
    lammps                                        # LAMMPS's lmp reads the lammps-dump export (tests/system/test_lammps_dump.py)
  )
fi
# ParaView (its Xdmf3 reader opens RUN.xdmf; about 440 MB) only on request: the slow label's check
# of the sidecar (tests/system/test_export.cpp) skips without it.
if [ "${1:-}" = "--paraview" ]; then
  packages+=(paraview python3-paraview xvfb xauth libgl1-mesa-dri)   # xvfb and Mesa: scripts/tools/paraview-snapshot
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
sudo=""
[ "$(id -u)" -ne 0 ] && sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
