#!/bin/bash
# One multi-process data-parallel job: one task per GPU (or per CPU slot), every task the same
# noiseerasar command. noiseerasar reads SLURM_PROCID / SLURM_NTASKS / SLURM_LOCALID and takes the
# first host of SLURM_JOB_NODELIST as the rendezvous (MASTER_PORT below), Gloo on CPU, NCCL on CUDA.
#   sbatch tools/slurm/ddp.sbatch run --config configs/nw-ucla-noise.json
#   sbatch tools/slurm/ddp.sbatch train --device cuda --modality bone --noise 0.8 --sync-bn
# Outputs are written by rank 0 only: the run directory must be on a file system every node sees.
#SBATCH --job-name=noiseerasar-ddp
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=4
#SBATCH --gpus-per-task=1
#SBATCH --cpus-per-task=8
#SBATCH --mem=64G
#SBATCH --time=24:00:00
#SBATCH --output=slurm-%x-%j.out
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: sbatch tools/slurm/ddp.sbatch SUBCOMMAND [OPTIONS]" >&2; exit 2; }
NE=${NOISEERASAR:-noiseerasar}
# a port per job, so two jobs on one node do not collide
export MASTER_PORT=${MASTER_PORT:-$((20000 + SLURM_JOB_ID % 20000))}
exec srun "$NE" "$@" --threads "${SLURM_CPUS_PER_TASK:-0}"
