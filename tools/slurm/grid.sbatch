#!/bin/bash
# One cell of a noiseerasar grid per array task. Submit with tools/slurm/submit.sh, or by hand:
#   N=$(noiseerasar grid --config CONFIG --out OUT --count)
#   sbatch --array=0-$((N-1)) tools/slurm/grid.sbatch CONFIG OUT
# Resources: edit the #SBATCH lines below (or override them on the sbatch command line). A GPU
# cell needs "device": "cuda" in the run config's train section.
#SBATCH --job-name=noiseerasar-grid
#SBATCH --cpus-per-task=8
#SBATCH --mem=32G
#SBATCH --time=24:00:00
#SBATCH --output=slurm-%x-%A_%a.out
##SBATCH --gres=gpu:1
set -euo pipefail
CONFIG=${1:?usage: sbatch --array=0-N tools/slurm/grid.sbatch GRID_CONFIG OUT_DIR}
OUT=${2:?usage: sbatch --array=0-N tools/slurm/grid.sbatch GRID_CONFIG OUT_DIR}
NE=${NOISEERASAR:-noiseerasar}
: "${SLURM_ARRAY_TASK_ID:?run this as a job array (sbatch --array=0-N)}"
# finished cells are skipped, so a requeued or resubmitted array only redoes what is missing
exec "$NE" grid --config "$CONFIG" --out "$OUT" --cell "$SLURM_ARRAY_TASK_ID" --threads "${SLURM_CPUS_PER_TASK:-0}"
