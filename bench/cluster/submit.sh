#!/usr/bin/env bash
# Submits bench/cluster/lifelong.sbatch as an array of N shards and a merge job that depends on it.
#
#   N=4 OUT=$PWD/target/slurm bench/cluster/submit.sh --trials 100 --seed 1
set -euo pipefail
cd "$(dirname "$0")/../.."
: "${OUT:?OUT must be set}" "${N:=4}"
export OUT N
tmpd=${TMPD_BIN:-target/release/tmpd}
mkdir -p "$OUT/logs"
array=$(sbatch --parsable --array=0-$((N - 1)) --export=ALL --output="$OUT/logs/shard-%a.out" \
    bench/cluster/lifelong.sbatch "$@")
shards=$(seq -f "$OUT/shard-%g" 0 $((N - 1)) | tr '\n' ' ')
sbatch --parsable --dependency=afterok:"$array" --job-name=tmpd-merge --output="$OUT/logs/merge.out" \
    --wrap="$tmpd bench merge $OUT/merged $shards"
echo "submitted array $array and its merge"
