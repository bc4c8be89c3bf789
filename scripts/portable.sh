#!/usr/bin/env bash
# Build the portable configuration (-DCOHPACK_NATIVE=OFF: no -march=native, so every lanes.hpp
# and system.cpp intrinsic takes its portable #else branch) into ${COHPACK_PORTABLE_BUILD:-
# build-portable} and run its lane and regression tests: the portable code must compile, and give
# the same bits as the native build (the regression tests compare 2000 dense-bed steps with the
# committed reference positions at deviation 0, on 1 and 2 threads). Part of CI (.ci/run).
#
#   scripts/portable.sh [CTEST ARGS...]
#
# Only the test binary is built (the CLI, VTK and the benchmarks do not depend on the
# configuration's intrinsics).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
build="${COHPACK_PORTABLE_BUILD:-build-portable}"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DCOHPACK_NATIVE=OFF >/dev/null
cmake --build "$build" -j "${COHPACK_JOBS:-$(nproc)}" --target cohpack_tests
cd "$build"
if grep -q -- '-march=native' sim/CMakeFiles/cohpack_sim.dir/flags.make; then
  echo "portable.sh: $build still compiles with -march=native" >&2
  exit 1
fi
ctest --output-on-failure -j "${COHPACK_JOBS:-$(nproc)}" -R '^lanes: |^Regression: |bit-identical|bit for bit|neighbour list' "$@"
