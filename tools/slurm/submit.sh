#!/usr/bin/env bash
# Submits a whole grid to SLURM: one array task per cell, then the report as a dependent job.
#   bash tools/slurm/submit.sh GRID_CONFIG OUT_DIR [extra sbatch options for the array...]
# NOISEERASAR=/path/to/noiseerasar selects the binary (default: noiseerasar on PATH).
set -euo pipefail
CONFIG=${1:?usage: submit.sh GRID_CONFIG OUT_DIR [sbatch options]}
OUT=${2:?usage: submit.sh GRID_CONFIG OUT_DIR [sbatch options]}
shift 2
NE=${NOISEERASAR:-noiseerasar}
HERE=$(cd "$(dirname "$0")" && pwd)
N=$("$NE" grid --config "$CONFIG" --out "$OUT" --count)
"$NE" grid --config "$CONFIG" --out "$OUT" --list >/dev/null  # writes OUT/grid/*.json now, before any task runs
ARRAY=$(sbatch --parsable --array=0-$((N - 1)) "$@" "$HERE/grid.sbatch" "$CONFIG" "$OUT")
REPORT=$(sbatch --parsable --dependency=afterany:"${ARRAY%%;*}" "$HERE/report.sbatch" "$OUT")
echo "grid: $N cells, array job $ARRAY; report job $REPORT -> $OUT/report/index.html"
