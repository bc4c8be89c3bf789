#!/usr/bin/env bash
# Install what is missing, build, and run the default scene (scenes/demo.toml) into out/demo.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
"${COHPACK_BUILD:-build}/cohpack" run scenes/demo.toml "$@"
