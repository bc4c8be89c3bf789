#!/usr/bin/env bash
# Configure and build cohpack (Release) into ${COHPACK_BUILD:-build}: every target (the CLI, the
# tests, the benchmarks), or only those named in COHPACK_TARGETS (e.g. COHPACK_TARGETS=cohpack).
# Extra arguments go to the CMake configure step.
set -euo pipefail
cd "$(dirname "$0")/.."
build="${COHPACK_BUILD:-build}"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release "$@"
targets=()
for t in ${COHPACK_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$build" -j "$(nproc)" "${targets[@]}"
