#!/usr/bin/env bash
# Install the Debian packages cohpack needs, only those missing (idempotent; apt-get update once).
set -euo pipefail
packages=(
  build-essential cmake git pkg-config
  libeigen3-dev libcli11-dev catch2 libtomlplusplus-dev nlohmann-json3-dev
  libvtk9-dev libosmesa6-dev
  libbenchmark-dev clang libclang-rt-14-dev
)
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
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
