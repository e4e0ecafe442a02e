"""A lifelong tethered-navigation trial from Python: a random benchmark scene, an anchor and five
goals; TMPD plans each step with the tether so far; the result is printed and, if matplotlib is
installed, drawn to lifelong.png (the scene, the executed path, the final taut tether).

    pip install ./crates/tmpd-py          # (matplotlib optional)
    python examples/python/lifelong.py [--seed 1] [--planner tmpd] [--out lifelong.png]
"""

import argparse

import numpy as np

import tmpd


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--planner", default="tmpd", choices=tmpd.planners())
    ap.add_argument("--out", default="lifelong.png")
    a = ap.parse_args()

    scene = tmpd.Scene.random(seed=a.seed)
    anchor, goals = tmpd.sample_trial(scene, seed=a.seed)
    tether = tmpd.TetherState(scene, anchor)
    planner = tmpd.Planner(a.planner)  # kept across steps: its caches too
    for k, goal in enumerate(goals):
        r = planner.plan(scene, tether.end, goal, tether=tether, seed=k)
        tether.append(r.path)
        print(f"step {k}: {len(r.path):3d} points, {r.time_s:.3f} s, max|W| {r.max_abs_winding:.3f}, "
              f"tangle-free {r.tangle_free}, tether {tether.length():.2f} m")

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no picture")
        return
    fig, ax = plt.subplots(figsize=(6, 6))
    for o in scene.obstacles:
        if o["type"] == "circle":
            ax.add_patch(plt.Circle(o["center"], o["radius"], color="0.6"))
        else:
            (cx, cy), (hx, hy) = o["center"], o["half_extents"]
            ax.add_patch(plt.Rectangle((cx - hx, cy - hy), 2 * hx, 2 * hy, color="0.6"))
    h, t = tether.history(), tether.taut()
    ax.plot(h[:, 0], h[:, 1], color="tab:blue", lw=1, label="executed path")
    ax.plot(t[:, 0], t[:, 1], color="tab:red", lw=2, label="taut tether")
    ax.plot(*anchor, "ks", label="anchor")
    ax.plot(goals[:, 0], goals[:, 1], "go", label="goals")
    (x0, y0), (x1, y1) = scene.bounds
    ax.set_xlim(x0, x1), ax.set_ylim(y0, y1), ax.set_aspect("equal"), ax.legend(loc="lower right")
    fig.savefig(a.out, dpi=120)
    print(f"picture: {a.out}")


if __name__ == "__main__":
    main()
