#!/usr/bin/env bash
# The main job: installs missing dependencies, builds, and runs the whole NoiseEraSAR pipeline on
# the built-in synthetic dataset (configs/demo.json). Results: runs/demo/summary.md
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/build.sh
./build/noiseerasar run --config configs/demo.json --jobs 2 "$@"
