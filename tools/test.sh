#!/usr/bin/env bash
# Installs missing dependencies, builds, and runs the whole Catch2 suite under ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/build.sh
cd "${BUILD_DIR:-build}"
ctest --output-on-failure -j "${CTEST_JOBS:-2}" "$@"
