#!/bin/bash
# Submits the campaign of sweep.sbatch and its merge, which starts once every task has ended.
set -euo pipefail
here=$(dirname "$0")
jid=$(sbatch --parsable "$here/sweep.sbatch")
sbatch --dependency=afterok:"$jid" "$here/merge.sbatch"
