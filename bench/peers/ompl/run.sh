#!/usr/bin/env bash
# Our RRTConnect vs OMPL's (Debian's libompl-dev) on the same 200 queries, in one run.
# Usage: bench/peers/ompl/run.sh [OUT_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
out="${1:-$root/target/ompl-peer}"
mkdir -p "$out"
if [ ! -e /usr/include/ompl-1.5/ompl/geometric/SimpleSetup.h ] && ! ls /usr/include/ompl*/ompl/geometric/SimpleSetup.h >/dev/null 2>&1; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libompl-dev
fi
inc=$(dirname "$(dirname "$(dirname "$(ls /usr/include/ompl*/ompl/geometric/SimpleSetup.h | head -1)")")")
g++ -O2 -std=c++17 -I"$inc" -I/usr/include/eigen3 "$root/bench/peers/ompl/rrtconnect.cpp" -o "$out/ompl-rrtconnect" -lompl
(cd "$root" && cargo bench -q -p tmpd-plan --bench rrt_queries -- "$out")
"$out/ompl-rrtconnect" "$out/queries.txt" 1.0 > "$out/ompl.txt"
python3 - "$out" <<'PY'
import statistics, sys
d = sys.argv[1]
def load(name):
    rows = [l.split() for l in open(f"{d}/{name}") if l.strip()]
    return [r[0] == "ok" for r in rows], [float(r[1]) for r in rows]
ok_a, t_a = load("ours.txt"); ok_b, t_b = load("ompl.txt")
n = len(t_a)
both = [i for i in range(n) if ok_a[i] and ok_b[i]]
ma, mb = statistics.median(t_a), statistics.median(t_b)
mab = statistics.median([t_a[i] for i in both]); mbb = statistics.median([t_b[i] for i in both])
print(f"queries: {n}")
print(f"success: ours {sum(ok_a)}/{n}, OMPL {sum(ok_b)}/{n}")
print(f"median time: ours {ma*1e6:.1f} us, OMPL {mb*1e6:.1f} us, ratio ours/OMPL {ma/mb:.3f}")
print(f"median time on queries both solved ({len(both)}): ours {mab*1e6:.1f} us, OMPL {mbb*1e6:.1f} us, ratio {mab/mbb:.3f}")
PY
