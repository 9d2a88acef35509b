#!/bin/bash
# Joins the shards of sweep.sbatch into $OUT/all (its samples.csv is the unsharded campaign's, byte for
# byte); submit it to run after the array: sbatch --dependency=afterok:$jid examples/cluster/merge.sbatch
#SBATCH --job-name=nmp-ilc-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
set -euo pipefail

OUT=${OUT:-mc}
nmp-ilc merge "$OUT"/shard-* --out "$OUT/all"
