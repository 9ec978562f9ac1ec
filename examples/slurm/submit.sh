#!/usr/bin/env bash
# Submits a swath sweep as a Slurm job array of SHARDS tasks (default 3) and a merge job that
# starts when all of them have succeeded. Prints the two job ids.
#   examples/slurm/submit.sh EXPERIMENT OUT
# Environment: SHARDS, SWATH (the binary; exported to the jobs), and any sbatch variables
# (SBATCH_PARTITION, SBATCH_ACCOUNT, ...). Job logs go to OUT/logs/.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
experiment=$(realpath "${1:?usage: submit.sh EXPERIMENT OUT}")
mkdir -p "${2:?usage: submit.sh EXPERIMENT OUT}/logs"
out=$(realpath "$2")
shards=${SHARDS:-3}
export SWATH=${SWATH:-swath}
sweep=$(sbatch --parsable --array="1-$shards" --output="$out/logs/%x-%A_%a.out" \
    "$here/sweep.sbatch" "$experiment" "$out")
sweep=${sweep%%;*}
merge=$(sbatch --parsable --dependency="afterok:$sweep" --kill-on-invalid-dep=yes \
    --output="$out/logs/%x-%j.out" "$here/merge.sbatch" "$out")
merge=${merge%%;*}
echo "$sweep $merge"
