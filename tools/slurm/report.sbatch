#!/bin/bash
# The report of a grid, as a job that starts when the array has ended (see tools/slurm/submit.sh):
#   sbatch --dependency=afterany:ARRAY_JOB_ID tools/slurm/report.sbatch OUT [REPORT_DIR]
#SBATCH --job-name=noiseerasar-report
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=00:30:00
#SBATCH --output=slurm-%x-%j.out
set -euo pipefail
OUT=${1:?usage: sbatch tools/slurm/report.sbatch GRID_DIR [REPORT_DIR]}
NE=${NOISEERASAR:-noiseerasar}
exec "$NE" report "$OUT" --out "${2:-$OUT/report}"
