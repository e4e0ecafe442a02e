"""The Python package's overhead over the same Rust calls (issue 18's targets: ≤ 5 % for TMPD,
≤ 50 µs for the classical planners), measured side by side in one run.

    cargo build --release -p tmpd-bench --example plan_calls
    python bench/python/overhead.py [--calls 200] [--out docs/results/python/overhead.json]

For each planner, the same query (a random dense2d scene, corners found by the same grid scan)
is planned and judged N times by one planner object: in Rust by `examples/plan_calls.rs`, in
Python by `tmpd.Planner(name).plan(...)`. The overhead is the difference of the median times per
call (also the minima, less sensitive to a shared machine).
"""

import argparse
import json
import os
import statistics
import subprocess
import time
from pathlib import Path

import tmpd

ROOT = Path(__file__).resolve().parents[2]


def corners(scene):
    grid = [(-0.9 + 0.05 * i, -0.9 + 0.05 * j) for i in range(8) for j in range(8)]
    a = next(p for p in grid if scene.is_free(p, 0.05))
    b = next((-x, -y) for (x, y) in grid if scene.is_free((-x, -y), 0.05))
    return a, b


def python_times(name, seed, n):
    scene = tmpd.Scene.random(seed)
    start, goal = corners(scene)
    p = tmpd.Planner(name)
    p.plan(scene, start, goal)  # warm: the scene's triangulation, the planner's caches, the model
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        p.plan(scene, start, goal, seed=0)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    exe = ROOT / "target/release/examples/plan_calls"
    rows = []
    for name in ["rrt-connect", "topo-rrt", "topo-vg", "topo-astar", "mpd", "tmpd"]:
        n = a.calls if name not in ("mpd", "tmpd") else max(5, a.calls // 20)
        rust = json.loads(subprocess.run([str(exe), name, str(a.seed), str(n)], capture_output=True, text=True, check=True).stdout)
        py_med, py_min = python_times(name, a.seed, n)
        row = {
            "planner": name,
            "calls": n,
            "rust_median_s": rust["median_s"],
            "python_median_s": py_med,
            "overhead_median_us": (py_med - rust["median_s"]) * 1e6,
            "overhead_median_ratio": py_med / rust["median_s"] - 1,
            "rust_min_s": rust["min_s"],
            "python_min_s": py_min,
            "overhead_min_us": (py_min - rust["min_s"]) * 1e6,
        }
        rows.append(row)
        print(f"{name:12s} rust {rust['median_s']*1e3:9.3f} ms  python {py_med*1e3:9.3f} ms  "
              f"overhead {row['overhead_median_us']:8.1f} µs ({100*row['overhead_median_ratio']:+.2f} %), "
              f"min {row['overhead_min_us']:7.1f} µs")
    if a.out:
        out = Path(a.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".tmp")
        tmp.write_text(json.dumps({"seed": a.seed, "cpu_count": os.cpu_count(), "rows": rows}, indent=2) + "\n")
        tmp.replace(out)


if __name__ == "__main__":
    main()
