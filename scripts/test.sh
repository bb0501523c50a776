#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to a tested build: installs what is missing,
# builds, and runs the test suite with ctest (about 3 minutes on 2 cores after a first build of about
# 6 minutes). The long hard cases
# (ctest label `slow`, about 2 minutes with -j2) run only with --slow. The default run includes
# the label `slurm`: a single-node Slurm cluster started and stopped by the test itself (as root;
# slurm-wlm and munge come from install-deps.sh) for `scripts/sweep submit`.
#   bash scripts/test.sh           # everything but the slow label
#   bash scripts/test.sh --slow    # the slow label only
set -euo pipefail
cd "$(dirname "$0")/.."
label=(-LE slow)
if [ "${1:-}" = "--slow" ]; then label=(-L slow); fi
if [ "${1:-}" = "--slow" ]; then
  bash scripts/install-deps.sh --paraview  # the slow label opens a run's XDMF sidecar with ParaView
else
  bash scripts/install-deps.sh
fi
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j "$(nproc)" "${label[@]}"
