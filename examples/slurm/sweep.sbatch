#!/usr/bin/env bash
# One shard of a swath sweep per array task:
#   sbatch --array=1-N sweep.sbatch EXPERIMENT OUT
# Task K of N writes OUT/shard-K (its own folder: shards never share one). A task that is
# requeued or rerun resumes from the records its folder already holds. SWATH names the binary
# (default: swath on PATH). submit.sh submits this and the merge after it.
#SBATCH --job-name=swath-sweep
#SBATCH --array=1-3
#SBATCH --cpus-per-task=1
set -euo pipefail
experiment=${1:?usage: sbatch --array=1-N sweep.sbatch EXPERIMENT OUT}
out=${2:?usage: sbatch --array=1-N sweep.sbatch EXPERIMENT OUT}
k=${SLURM_ARRAY_TASK_ID:?not in a Slurm job array}
n=${SLURM_ARRAY_TASK_COUNT:?not in a Slurm job array}
exec "${SWATH:-swath}" sweep "$experiment" --out "$out/shard-$k" --shard "$k/$n" \
    --threads "${SLURM_CPUS_PER_TASK:-1}"
