#!/usr/bin/env bash
# Install what is missing, build, and run every test (ctest).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
cd "${COHPACK_BUILD:-build}"
ctest --output-on-failure -j "$(nproc)" "$@"
