#!/usr/bin/env bash
# A climb sweep as a Slurm job array, one shard per array task, on a shared file system.
#
#   sbatch --array=0-$((N-1)) deploy/slurm/sweep.sbatch SWEEP.toml OUT_DIR
#   # when the array is done:
#   climb sweep merge OUT_DIR/shard-* --out OUT_DIR/merged && climb sweep report OUT_DIR/merged
#
# Task I of N runs the runs whose index is I mod N (`climb sweep` reads SLURM_ARRAY_TASK_ID
# and SLURM_ARRAY_TASK_COUNT) into OUT_DIR/shard-I. The array must be contiguous (0-(N-1) or
# any a-b, no step). A requeued or resubmitted task skips the runs it already finished.
# CLIMB names the binary (default: `climb` on PATH); the sweep file, its base scene and the
# URDF must be readable at the same path on every node. Give a task more cores with
# --cpus-per-task; it runs that many workers.
#SBATCH --job-name=climb-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=climb-sweep-%A_%a.out
set -euo pipefail
sweep=${1:?usage: sbatch --array=0-N deploy/slurm/sweep.sbatch SWEEP.toml OUT_DIR}
out=${2:?usage: sbatch --array=0-N deploy/slurm/sweep.sbatch SWEEP.toml OUT_DIR}
: "${SLURM_ARRAY_TASK_ID:?submit as an array: sbatch --array=0-N ...}"
exec "${CLIMB:-climb}" sweep "$sweep" --out "$out/shard-$SLURM_ARRAY_TASK_ID" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}"
