#!/usr/bin/env bash
# The lifelong benchmark in N shards run side by side by GNU parallel on one machine, then merged.
#
#   bench/cluster/parallel.sh OUT [N] [tmpd bench lifelong options...]
#   e.g. bench/cluster/parallel.sh target/sharded 4 --trials 100 --seed 1 --planners topo-vg,topo-astar
#
# Each shard writes OUT/shard-I (resumable: rerun the same command after an interruption); the
# merge writes OUT/merged: the same trials and non-timing figures as the unsharded run.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:?usage: parallel.sh OUT [N] [options...]}
n=${2:-4}
shift $(( $# >= 2 ? 2 : 1 ))
tmpd=${TMPD_BIN:-target/release/tmpd}
[ -x "$tmpd" ] || cargo build --release -p tmpd
# Each shard gets an equal share of the cores (--jobs 1 when there are more shards than cores).
jobs=$(( $(nproc) / n )); [ "$jobs" -ge 1 ] || jobs=1
seq 0 $((n - 1)) | parallel --halt now,fail=1 --line-buffer \
    "$tmpd" bench lifelong --shard {}/"$n" --out "$out/shard-{}" --jobs "$jobs" --no-figures "$@"
"$tmpd" bench merge "$out/merged" $(seq -f "$out/shard-%g" 0 $((n - 1)))
