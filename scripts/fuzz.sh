#!/usr/bin/env bash
# Fuzz the scene loader (sim/scene.cpp, with toml++ compiled in and instrumented) with libFuzzer
# under ASan + UBSan for a bounded time (issue 7).
#
#   scripts/fuzz.sh [SECONDS]   build tests/fuzz into ${COHPACK_FUZZ_BUILD:-build-fuzz} and fuzz
#                               for SECONDS (default 60); exits non-zero on a crash, a hang
#                               (> 5 s on one input), more than 512 MB RSS, a sanitizer report or
#                               an exception other than SceneError. The failing input is written
#                               to BUILD/artifacts/ and the command to replay it is printed.
#   scripts/fuzz.sh --merge     minimize everything found so far (BUILD/corpus) together with
#                               the committed corpus and the seeds into tests/fuzz/corpus
#                               (libFuzzer -set_cover_merge=1 on edges, then at most
#                               COHPACK_FUZZ_CORPUS_MAX=190 inputs, greedily; needs python3).
#   scripts/fuzz.sh --replay    run every committed input once (tests/fuzz/corpus, scenes/,
#                               tests/bad_scenes/): a quick regression check.
#
# Inputs found while fuzzing go to BUILD/corpus (not committed); seeds are read from
# tests/fuzz/corpus, scenes/ and tests/bad_scenes/. One process (the machine has 2 shared cores).
# Needs only what scripts/setup.sh --fuzz installs (clang, libclang-rt-14-dev; it is run first). CI runs
# `scripts/fuzz.sh 120` (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --fuzz

build="${COHPACK_FUZZ_BUILD:-build-fuzz}"
cxx="${COHPACK_FUZZ_CXX:-}"
if [[ -z "$cxx" ]]; then
  for c in clang++ clang++-14; do
    if command -v "$c" >/dev/null; then cxx="$c"; break; fi
  done
fi
[[ -n "$cxx" ]] || { echo "fuzz.sh: clang++ not found (apt-get install clang libclang-rt-dev)" >&2; exit 1; }

# libFuzzer is in libclang-rt-NN-dev, only a Recommends of clang on Debian.
probe="$(mktemp -d)"
echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' \
  > "$probe/t.cpp"
if ! "$cxx" -fsanitize=fuzzer,address,undefined "$probe/t.cpp" -o "$probe/t" 2>"$probe/err"; then
  cat "$probe/err" >&2
  echo "fuzz.sh: $cxx cannot link libFuzzer: apt-get install libclang-rt-14-dev" >&2
  rm -rf "$probe"
  exit 1
fi
rm -rf "$probe"

mode=fuzz
seconds=60
case "${1:-}" in
  --merge) mode=merge ;;
  --replay) mode=replay ;;
  "") ;;
  *[!0-9]*) echo "usage: scripts/fuzz.sh [SECONDS | --merge | --replay]" >&2; exit 2 ;;
  *) seconds="$1" ;;
esac

cmake -S tests/fuzz -B "$build" -DCMAKE_CXX_COMPILER="$cxx" >/dev/null
cmake --build "$build" -j "${COHPACK_JOBS:-2}"

fuzzer="$build/scene_fuzzer"
work="$build/corpus"
mkdir -p "$work" "$build/artifacts" tests/fuzz/corpus
seeds=(tests/fuzz/corpus scenes)
[[ -d tests/bad_scenes ]] && seeds+=(tests/bad_scenes)

# Limits of the issue: any input taking > 5 s or > 512 MB is a bug. libFuzzer also reports an
# input after which memory is leaked (LeakSanitizer).
opts=(-rss_limit_mb=512 -malloc_limit_mb=512 -timeout=5 -max_len=8192
      -dict=tests/fuzz/scene.dict -artifact_prefix="$build/artifacts/" -print_final_stats=1)
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}"

case "$mode" in
  fuzz)
    echo "fuzz.sh: fuzzing the scene loader for ${seconds} s ($fuzzer)"
    status=0
    "$fuzzer" "${opts[@]}" -max_total_time="$seconds" "$work" "${seeds[@]}" || status=$?
    if [[ $status -ne 0 ]]; then
      echo "fuzz.sh: FAILED (exit $status). Inputs that failed:" >&2
      ls -t "$build/artifacts" | head -5 | sed "s|^|  $build/artifacts/|" >&2
      echo "replay one with: $fuzzer $build/artifacts/FILE" >&2
      exit 1
    fi
    echo "fuzz.sh: no crash in ${seconds} s"
    ;;
  merge)
    # 1. The smallest set of inputs covering the same edges (hit counts ignored).
    tmp="$(mktemp -d "$build/merge.XXXXXX")"
    "$fuzzer" "${opts[@]}" -set_cover_merge=1 -use_counters=0 "$tmp" \
      tests/fuzz/corpus "$work" "${seeds[@]:1}" 2>&1 | grep '^MERGE-OUTER: [0-9]' || true
    # 2. Still more than $max files: keep the $max that cover the most (greedy, by the edge
    #    features of each input alone), so the committed corpus stays small.
    max="${COHPACK_FUZZ_CORPUS_MAX:-190}"
    if [[ $(ls "$tmp" | wc -l) -gt $max ]]; then
      feat="$build/merge-features"
      rm -rf "$feat" && mkdir -p "$feat/one" "$feat/out" "$feat/sets"
      for f in "$tmp"/*; do
        rm -rf "$feat/one"/* "$feat/out"/* && cp "$f" "$feat/one/"
        "$fuzzer" -runs=0 -use_counters=0 -features_dir="$feat/out" "$feat/one" >/dev/null 2>&1
        cat "$feat/out"/* > "$feat/sets/$(basename "$f")" 2>/dev/null || true
      done
      python3 - "$tmp" "$feat/sets" "$max" <<'PY'
import os, struct, sys
corpus, sets_dir, cap = sys.argv[1], sys.argv[2], int(sys.argv[3])
sets = {}
for f in os.listdir(sets_dir):
    b = open(os.path.join(sets_dir, f), 'rb').read()
    sets[f] = set(struct.unpack('<%dI' % (len(b) // 4), b))
size = {f: os.path.getsize(os.path.join(corpus, f)) for f in sets}
every = set().union(*sets.values()) if sets else set()
covered, chosen = set(), []
while len(chosen) < cap:
    best = max(sets, key=lambda f: (len(sets[f] - covered), -size[f]))
    if not sets[best] - covered:
        break
    chosen.append(best)
    covered |= sets.pop(best)
keep = set(chosen)
for f in os.listdir(corpus):
    if f not in keep:
        os.remove(os.path.join(corpus, f))
print('fuzz.sh: kept %d inputs covering %d of %d edge features (%.1f%%)'
      % (len(chosen), len(covered), len(every), 100.0 * len(covered) / max(1, len(every))))
PY
    fi
    rm -rf tests/fuzz/corpus
    mv "$tmp" tests/fuzz/corpus
    echo "fuzz.sh: tests/fuzz/corpus: $(ls tests/fuzz/corpus | wc -l) files," \
      "$(du -sh tests/fuzz/corpus | cut -f1)"
    ;;
  replay)
    mapfile -t files < <(find "${seeds[@]}" -type f | sort)
    "$fuzzer" "${opts[@]}" -runs=0 "${files[@]}" >/dev/null 2>"$build/replay.log" ||
      { cat "$build/replay.log" >&2; echo "fuzz.sh: replay FAILED" >&2; exit 1; }
    echo "fuzz.sh: replayed ${#files[@]} inputs, no failure"
    ;;
esac
