#!/usr/bin/env bash
# Install what is missing, build the cohpack program (only it: not the tests and benchmarks),
# and run the default scene (scenes/demo.toml) into out/demo. Extra arguments go to `cohpack run`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
COHPACK_TARGETS=cohpack bash scripts/build.sh
"${COHPACK_BUILD:-build}/cohpack" run scenes/demo.toml "$@"
