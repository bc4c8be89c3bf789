#!/usr/bin/env bash
# Install the Debian packages cohpack needs, only those missing (idempotent; apt-get update once).
#
#   scripts/setup.sh          what building, running and testing cohpack need
#   scripts/setup.sh --fuzz   also clang and libFuzzer's runtime (scripts/fuzz.sh)
#
# Installing needs root: as root it runs apt-get, otherwise sudo apt-get. Without either it
# lists the missing packages and the command that installs them, and exits 1.
set -euo pipefail
packages=(
  build-essential cmake git pkg-config
  libeigen3-dev libcli11-dev catch2 libtomlplusplus-dev nlohmann-json3-dev
  libvtk9-dev libosmesa6-dev libexpat1-dev voro++-dev
)
for arg in "$@"; do
  case "$arg" in
    --fuzz) packages+=(clang libclang-rt-14-dev) ;;
    *) echo "setup: unknown option '$arg' (expected --fuzz)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi
echo "setup: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  if ! command -v sudo >/dev/null 2>&1; then
    echo "setup: these Debian packages are missing: ${missing[*]}" >&2
    echo "setup: installing them needs root, and there is no sudo here. Run this script as root," >&2
    echo "setup: or have an administrator run:" >&2
    echo "  apt-get update && apt-get install --no-install-recommends ${missing[*]}" >&2
    exit 1
  fi
  sudo="sudo"
fi
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
