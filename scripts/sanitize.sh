#!/usr/bin/env bash
# Build the tests and the CLI with AddressSanitizer + UndefinedBehaviorSanitizer (issue 7) into
# ${COHPACK_ASAN_BUILD:-build-asan} and run them with ctest. Exits non-zero on a failing test
# and on any sanitizer report (ASan, LeakSanitizer, UBSan), also one from a child process (the
# CLI tests run the instrumented cohpack binary): every report is written to
# BUILD/sanitizer-logs/ and printed at the end.
#
#   scripts/sanitize.sh [CTEST ARGS...]   e.g. scripts/sanitize.sh -R scene
#
# Environment:
#   COHPACK_SANITIZE_CXX      compiler (default g++, the project's compiler; clang++ works too)
#   COHPACK_JOBS              build and ctest parallelism (default 2)
#   COHPACK_SANITIZE_EXCLUDE  ctest -E regex of tests to leave out (default: none, every test runs).
#                             CI (.ci/run) leaves out the long physics runs (energy balance, elastic
#                             gas, the 4500-particle regression runs; 1.5-4 min each here): the
#                             build takes 10-25 min and the rest of the suite 5-12 min on 2 cores,
#                             depending on what else the machine runs.
#   COHPACK_SANITIZE_VIZ      OFF to skip building and running the viz tests (cohpack_viz_tests,
#                             "viz/..."); cohpack_viz itself is always built (the CLI links it)
#                             and the CLI tests run it, renders included.
#   COHPACK_SANITIZE_TIMEOUT  per-test time limit in s (default 900)
#
# Needs only what scripts/setup.sh installs (g++ brings libasan/libubsan; it is run first) and
# builds into its own folder, so build/ is left alone. Part of CI (.ci/run).
#
# Known and suppressed: LeakSanitizer reports ~0.5 KB per process allocated inside libOSMesa
# (from OSMesaMakeCurrent) that Mesa keeps after OSMesaDestroyContext (viz/offscreen.cpp does
# destroy its context). Uninstrumented system libraries (toml++, VTK, Mesa) are not checked for
# memory errors; the scene parser, toml++ included, is covered by scripts/fuzz.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

build="${COHPACK_ASAN_BUILD:-build-asan}"
cxx="${COHPACK_SANITIZE_CXX:-g++}"
jobs="${COHPACK_JOBS:-2}"
viz="${COHPACK_SANITIZE_VIZ:-ON}"
timeout="${COHPACK_SANITIZE_TIMEOUT:-900}"
exclude="${COHPACK_SANITIZE_EXCLUDE:-}"

san="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
# With the instrumentation, GCC 12 reports 'may be used uninitialized' inside libstdc++'s
# std::function wherever a test uses std::regex (false positives in system headers: 10-40 per
# build); the normal builds keep the warning and have none.
quiet="-Wno-maybe-uninitialized"
mkdir -p "$build"
build_abs="$(cd "$build" && pwd)"
logs="$build_abs/sanitizer-logs"

# Reports go to files (and so are seen even when a test expects a non-zero exit of the CLI);
# the build's test discovery (catch_discover_tests runs cohpack_tests) is checked the same way.
mkdir -p "$logs"
rm -f "$logs"/*
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:strict_string_checks=1:check_initialization_order=1:log_path=$logs/asan"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:log_path=$logs/ubsan"
cat > "$build_abs/lsan.supp" <<'SUPP'
# Written by scripts/sanitize.sh. Mesa keeps these after OSMesaDestroyContext (not cohpack's).
leak:libOSMesa.so
SUPP
export LSAN_OPTIONS="suppressions=$build_abs/lsan.supp:print_suppressions=0"

start=$SECONDS
# Debug build type with -O1: assertions (Eigen's too) stay on, and the sanitizers stay fast.
cmake -S . -B "$build" \
  -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" \
  -DCMAKE_CXX_FLAGS="$san $quiet" \
  -DCMAKE_EXE_LINKER_FLAGS="$san" \
  -DCMAKE_SHARED_LINKER_FLAGS="$san" \
  -DCOHPACK_BUILD_TESTS=ON \
  -DCOHPACK_BUILD_BENCH=OFF \
  --no-warn-unused-cli >/dev/null

targets=(cohpack cohpack_tests)
if [[ "$viz" == ON ]]; then
  targets+=(cohpack_viz_tests)
fi
cmake --build "$build" -j "$jobs" --target "${targets[@]}"
built=$SECONDS
echo "sanitize.sh: built ${targets[*]} in $((built - start)) s"

status=0
(
  cd "$build"
  args=(--output-on-failure -j "$jobs" --timeout "$timeout")
  ex="$exclude"
  [[ "$viz" == ON ]] || ex="${ex:+$ex|}^viz/|^cohpack_viz_tests_NOT_BUILT"
  [[ -n "$ex" ]] && args+=(-E "$ex")
  ctest "${args[@]}" "$@"
) || status=$?
echo "sanitize.sh: ctest took $((SECONDS - built)) s (total $((SECONDS - start)) s)"

if compgen -G "$logs/*" >/dev/null; then
  echo "sanitize.sh: SANITIZER REPORTS:" >&2
  for f in "$logs"/*; do
    echo "===== $f" >&2
    cat "$f" >&2
  done
  exit 1
fi
if [[ $status -ne 0 ]]; then
  echo "sanitize.sh: tests FAILED under the sanitizers" >&2
  exit "$status"
fi
echo "sanitize.sh: all tests passed, no sanitizer report"
