#!/usr/bin/env bash
# Joins the shard folders OUT/shard-* into OUT/merged, whose tables are byte for byte those of
# an unsharded sweep. Submitted by submit.sh with --dependency=afterok on the sweep array.
#SBATCH --job-name=swath-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
out=${1:?usage: sbatch merge.sbatch OUT}
exec "${SWATH:-swath}" merge "$out"/shard-* --out "$out/merged"
