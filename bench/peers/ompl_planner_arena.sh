#!/usr/bin/env bash
# Loads a tmpd benchmark run into OMPL's benchmark database with OMPL's own script, and checks
# that every planning step became one row of `runs` (with our columns).
#
#   bench/peers/ompl_planner_arena.sh [RUN_DIR] [OUT_DIR]     (default: docs/results/lifelong, target/ompl)
#
# Installs Debian's ompl-demos (it ships /usr/bin/ompl_benchmark_statistics) if it is missing.
# Open OUT_DIR/results.db in Planner Arena (plannerarena.org, "Change database", or a local
# `ompl_planner_arena` where installed).
set -euo pipefail
cd "$(dirname "$0")/../.."
run=${1:-docs/results/lifelong}
out=${2:-target/ompl}
mkdir -p "$out"
if [ ! -x /usr/bin/ompl_benchmark_statistics ]; then
    (apt-get install -y -q ompl-demos || sudo apt-get install -y -q ompl-demos) >/dev/null
fi
tmpd=${TMPD_BIN:-target/release/tmpd}
[ -x "$tmpd" ] || cargo build --release -p tmpd
"$tmpd" bench export-ompl "$run" "$out/run.log" >&2
rm -f "$out/results.db"
python3 /usr/bin/ompl_benchmark_statistics "$out/run.log" -d "$out/results.db" > "$out/load.txt"
python3 - "$run/trials.jsonl" "$out/results.db" <<'PY'
import json, sqlite3, sys
steps = {}
for line in open(sys.argv[1]):
    r = json.loads(line)
    steps[r["planner"]] = steps.get(r["planner"], 0) + len(r["steps"])
db = sqlite3.connect(sys.argv[2])
rows = dict(db.execute("select p.name, count(*) from runs r join plannerConfigs p on r.plannerid = p.id group by p.name"))
cols = [c[1] for c in db.execute("pragma table_info(runs)")]
ours = ["tangle_free", "tangle_free_along", "max_abs_winding", "topo_energy", "tether_length", "trial", "step"]
missing = [c for c in ours if c not in cols]
report = {"steps_in_trials_jsonl": sum(steps.values()), "rows_in_runs": sum(rows.values()),
          "per_planner": {p: [steps[p], rows.get("tmpd_" + p, 0)] for p in steps}, "missing_columns": missing}
print(json.dumps(report, indent=1))
ok = not missing and all(a == b for a, b in report["per_planner"].values())
sys.exit(0 if ok else 1)
PY
