#!/usr/bin/env bash
# The lifelong benchmark as a Slurm job array: one shard per array task, then a merge job that
# runs after every task succeeded.
#
#   N=4 OUT=$PWD/target/slurm bench/cluster/submit.sh [tmpd bench lifelong options...]
#
# (submit.sh submits this array with --array=0-$((N-1)) and the dependent merge job.)
#SBATCH --job-name=tmpd-lifelong
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${OUT:?OUT must be set}" "${N:?N must be set}"
tmpd=${TMPD_BIN:-target/release/tmpd}
"$tmpd" bench lifelong --shard "$SLURM_ARRAY_TASK_ID/$N" --out "$OUT/shard-$SLURM_ARRAY_TASK_ID" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --no-figures "$@"
