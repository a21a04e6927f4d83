#!/usr/bin/env bash
# Installs noiseerasar's build and run dependencies from Debian (bookworm). Idempotent: installs
# only what is missing, and runs apt-get update only when something has to be installed.
set -euo pipefail
PKGS=(cmake ninja-build g++ libtorch-dev libcxxopts-dev nlohmann-json3-dev libfmt-dev catch2
      libzip-dev zipcmp zipmerge ziptool libopenblas0-pthread python3-matplotlib libgloo-dev)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all dependencies present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
