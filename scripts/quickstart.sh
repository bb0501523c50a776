#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to a first result: installs what the main job
# needs and is missing, builds the binary, and runs the default scene (100 discs, smooth bed, 20 degrees, 5 s of simulated time: under a second after the build).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh --main   # the build and reading a run; scripts/test.sh adds the rest
bash scripts/build.sh --binary        # the test suite is built by scripts/test.sh
mkdir -p out
build/chute-sim check configs/quick-smooth-20.yaml
build/chute-sim run configs/quick-smooth-20.yaml -o out/quick-smooth-20.h5 --overwrite
echo "inspect it with: h5dump -H out/quick-smooth-20.h5   or   /usr/bin/python3 -c 'import h5py; ...'"
