#!/usr/bin/env bash
# Configure and build cohpack (Release) into ${COHPACK_BUILD:-build}.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${COHPACK_BUILD:-build}"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build "$build" -j "$(nproc)"
