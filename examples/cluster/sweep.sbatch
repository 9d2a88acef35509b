#!/bin/bash
# A Monte Carlo campaign as a Slurm job array: task k runs shard k of 8 (`--shard auto/8` reads
# SLURM_ARRAY_TASK_ID), each into its own folder; merge.sbatch joins them once every task has ended:
#
#   jid=$(sbatch --parsable examples/cluster/sweep.sbatch)
#   sbatch --dependency=afterok:$jid examples/cluster/merge.sbatch
#
# (submit-slurm.sh does both). The campaign's settings below can be overridden in the environment that
# sbatch passes on (SAMPLES=200 sbatch ...); they must be the same for every task. A task that is run again
# (requeued after a node failure, or resubmitted with `sbatch --array=3,7 ...`) continues its folder with
# --resume; a resubmitted subset needs --shard-base 1 (uncomment it below) so that task 3 stays shard 3.
#SBATCH --job-name=nmp-ilc-sweep
#SBATCH --array=1-8
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --requeue
set -euo pipefail

SHARDS=8                         # the number of tasks in --array above
PRESET=${PRESET:-paper-fig9}
SAMPLES=${SAMPLES:-10000}
SEED=${SEED:-7}
OUT=${OUT:-mc}
SHARD_BASE=()                    # SHARD_BASE=(--shard-base 1) for a resubmitted subset of the array

dir="$OUT/shard-$SLURM_ARRAY_TASK_ID"
if [ -f "$dir/sweep.json" ]; then where=(--resume "$dir"); else where=(--out "$dir"); fi
nmp-ilc sweep --preset "$PRESET" --samples "$SAMPLES" --seed "$SEED" \
    --shard "auto/$SHARDS" ${SHARD_BASE[@]+"${SHARD_BASE[@]}"} --threads "${SLURM_CPUS_PER_TASK:-1}" "${where[@]}"
