#!/usr/bin/env python3
"""Independent cross-check of `tmpd topo` (pure Python 3.11 standard library).

Everything here is implemented from the geometric definitions, not from the
Rust sources:

* exact signed distance from a segment to a circle / axis-aligned box,
* fractional winding number of a polyline about a point,
* homotopy class of a polyline in the plane minus the obstacles, via the
  crossing word with parallel rays cast from every obstacle centre, reduced in
  the free group.

Run `python3 check.py --self-test` to test the helpers (no binary needed), or
`python3 check.py [--tmpd BIN] [--scenes N] [--paths-per-scene M] [--seed S]`
for the full cross-check.  Ends with a line "N passed, M failed"; exit code 1
on any failure.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile

TAU = 2.0 * math.pi
RAY_ANGLE = 1.234567  # generic direction of the cut rays
CLEARANCE = 1e-3  # generated paths keep at least this clearance
THRESHOLD = 0.95

TOL_WINDING = 1e-9
TOL_WINDING_HOMOTOPY = 1e-6
TOL_ENDPOINT = 1e-12
TOL_PENETRATION = 1e-4
TOL_BOUNDS = 1e-9
TOL_LENGTH = 1e-9
TOL_BEND_ON_BOUNDARY = 1e-4
BEND_ANGLE = 1e-9
TOL_ENERGY_REL = 1e-9


# --------------------------------------------------------------------------
# basic vector helpers (points are tuples (x, y))
# --------------------------------------------------------------------------

def sub(a, b):
    return (a[0] - b[0], a[1] - b[1])


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1]


def norm(a):
    return math.hypot(a[0], a[1])


def dist(a, b):
    return math.hypot(a[0] - b[0], a[1] - b[1])


def point_segment_distance(p, a, b):
    ab = sub(b, a)
    ap = sub(p, a)
    l2 = dot(ab, ab)
    if l2 == 0.0:
        return norm(ap)
    t = dot(ap, ab) / l2
    if t <= 0.0:
        return norm(ap)
    if t >= 1.0:
        return dist(p, b)
    q = (a[0] + t * ab[0], a[1] + t * ab[1])
    return dist(p, q)


def polyline_length(pts):
    return math.fsum(dist(pts[i], pts[i + 1]) for i in range(len(pts) - 1))


# --------------------------------------------------------------------------
# obstacles
# --------------------------------------------------------------------------

class Circle:
    kind = "circle"

    def __init__(self, center, radius):
        self.c = (float(center[0]), float(center[1]))
        self.r = float(radius)

    @property
    def orbit_base(self):
        return self.r

    def sdf(self, p):
        return dist(p, self.c) - self.r

    def seg_sdf(self, a, b):
        """Exact min over the segment of the signed distance."""
        return point_segment_distance(self.c, a, b) - self.r

    def __repr__(self):
        return f"circle(c={self.c}, r={self.r})"


class Box:
    kind = "box"

    def __init__(self, center, half):
        self.c = (float(center[0]), float(center[1]))
        self.h = (float(half[0]), float(half[1]))
        cx, cy = self.c
        hx, hy = self.h
        self.corners = [(cx - hx, cy - hy), (cx + hx, cy - hy),
                        (cx + hx, cy + hy), (cx - hx, cy + hy)]

    @property
    def orbit_base(self):
        return math.hypot(self.h[0], self.h[1])

    def sdf(self, p):
        dx = abs(p[0] - self.c[0]) - self.h[0]
        dy = abs(p[1] - self.c[1]) - self.h[1]
        out = math.hypot(max(dx, 0.0), max(dy, 0.0))
        return out + min(max(dx, dy), 0.0)

    def seg_sdf(self, a, b):
        """Exact min over the segment of the signed distance to the box.

        If the segment misses the box, the distance between two disjoint
        convex sets (segment, rectangle) is attained at a vertex of one of
        them: an endpoint of the segment or a corner of the box.  If it meets
        the box, the minimum is negative and attained inside the box, where
        the sdf is max(|x-cx|-hx, |y-cy|-hy): piecewise linear and convex in
        the segment parameter, so its minimum is at a breakpoint (x = cx,
        y = cy, or one of the four lines where the two terms are equal) or at
        an end of the clipped interval (where the sdf is 0 or the segment
        endpoint).  Taking the min of the true sdf over all these candidate
        points together with the corner-to-segment distances (all are upper
        bounds of the true min) is exact in both cases.
        """
        best = min(self.sdf(a), self.sdf(b))
        for q in self.corners:
            d = point_segment_distance(q, a, b)
            if d < best:
                best = d
        ex, ey = b[0] - a[0], b[1] - a[1]
        ux, uy = a[0] - self.c[0], a[1] - self.c[1]  # a relative to centre
        hx, hy = self.h
        ts = []
        if ex != 0.0:
            ts.append(-ux / ex)
        if ey != 0.0:
            ts.append(-uy / ey)
        # sx*(ux + t ex) - hx = sy*(uy + t ey) - hy
        for sx in (1.0, -1.0):
            for sy in (1.0, -1.0):
                den = sx * ex - sy * ey
                if den != 0.0:
                    ts.append((sy * uy - hy - sx * ux + hx) / den)
        for t in ts:
            if 0.0 < t < 1.0:
                p = (a[0] + t * ex, a[1] + t * ey)
                d = self.sdf(p)
                if d < best:
                    best = d
        return best

    def __repr__(self):
        return f"box(c={self.c}, h={self.h})"


class Scene:
    def __init__(self, data):
        b = data["bounds"]
        self.lo = (float(b["min"][0]), float(b["min"][1]))
        self.hi = (float(b["max"][0]), float(b["max"][1]))
        self.obs = []
        for o in data["obstacles"]:
            t = o["type"]
            if t == "circle":
                self.obs.append(Circle(o["center"], o["radius"]))
            elif t == "box":
                self.obs.append(Box(o["center"], o["half_extents"]))
            else:
                raise ValueError(f"unknown obstacle type {t!r}")

    def in_bounds(self, p, margin=0.0):
        return (self.lo[0] + margin <= p[0] <= self.hi[0] - margin and
                self.lo[1] + margin <= p[1] <= self.hi[1] - margin)

    def point_clear(self, p, clearance=CLEARANCE):
        return self.in_bounds(p, clearance) and all(o.sdf(p) >= clearance for o in self.obs)

    def seg_clear(self, a, b, clearance=CLEARANCE):
        if not (self.in_bounds(a, clearance) and self.in_bounds(b, clearance)):
            return False
        return all(o.seg_sdf(a, b) >= clearance for o in self.obs)

    def path_clear(self, pts, clearance=CLEARANCE):
        return all(self.seg_clear(pts[i], pts[i + 1], clearance) for i in range(len(pts) - 1))


# --------------------------------------------------------------------------
# winding numbers and crossing words
# --------------------------------------------------------------------------

def winding(pts, c):
    """Fractional winding number of the polyline about point c."""
    acc = []
    for i in range(len(pts) - 1):
        u = sub(pts[i], c)
        v = sub(pts[i + 1], c)
        acc.append(math.atan2(cross(u, v), dot(u, v)))
    return math.fsum(acc) / TAU


class RayTie(Exception):
    pass


def crossing_word(pts, centers, angle):
    """Sequence of (obstacle index, +-1) for the crossings of the polyline
    with the rays {c_i + s d : s > 0}, d = (cos angle, sin angle), in order
    along the path.  +1 when crossing from the right of the ray to its left
    (counter-clockwise about c_i).  Raises RayTie if a vertex lies (almost)
    on a ray."""
    d = (math.cos(angle), math.sin(angle))
    word = []
    # side values for all vertices / centres
    sides = []
    for c in centers:
        row = []
        for p in pts:
            w = sub(p, c)
            f = cross(d, w)
            if abs(f) < 1e-11 and dot(w, d) > 0.0:
                raise RayTie()
            row.append(f)
        sides.append(row)
    for k in range(len(pts) - 1):
        p, q = pts[k], pts[k + 1]
        hits = []
        for i, c in enumerate(centers):
            fp, fq = sides[i][k], sides[i][k + 1]
            if (fp < 0.0) == (fq < 0.0):
                continue
            t = fp / (fp - fq)
            x = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
            s = dot(sub(x, c), d)
            if abs(s) < 1e-11:
                raise RayTie()  # segment through the centre (impossible if clear)
            if s > 0.0:
                hits.append((t, i, 1 if fp < 0.0 else -1))
        hits.sort()
        for j in range(1, len(hits)):
            if hits[j][0] - hits[j - 1][0] < 1e-14:
                raise RayTie()
        word.extend((i, s) for _, i, s in hits)
    return word


def inverse_word(w):
    return [(i, -s) for i, s in reversed(w)]


def reduce_word(w):
    st = []
    for g in w:
        if st and st[-1][0] == g[0] and st[-1][1] == -g[1]:
            st.pop()
        else:
            st.append(g)
    return st


def loop_reduced_word(path, taut, centers):
    """Reduced word of the closed loop path . reverse(taut)."""
    angle = RAY_ANGLE
    for _ in range(20):
        try:
            w1 = crossing_word(path, centers, angle)
            w2 = crossing_word(taut, centers, angle)
            return reduce_word(w1 + inverse_word(w2)), angle
        except RayTie:
            angle += 0.0137
    raise RuntimeError("could not find a ray direction without ties")


# --------------------------------------------------------------------------
# path generators
# --------------------------------------------------------------------------

def random_free_point(scene, rng, tries=2000):
    for _ in range(tries):
        p = (rng.uniform(scene.lo[0], scene.hi[0]), rng.uniform(scene.lo[1], scene.hi[1]))
        if scene.point_clear(p, 2 * CLEARANCE):
            return p
    return None


def random_walk(scene, rng, start, n_points, heading=None):
    """Wandering walk from start: step 0.03-0.08, smoothly varying heading,
    rejecting steps that come within CLEARANCE of an obstacle or the bounds."""
    pts = [start]
    h = rng.uniform(0, TAU) if heading is None else heading
    fails = 0
    while len(pts) < n_points and fails < 400:
        step = rng.uniform(0.03, 0.08)
        hh = h + rng.gauss(0.0, 0.5) if fails == 0 else rng.uniform(0, TAU)
        p = pts[-1]
        q = (p[0] + step * math.cos(hh), p[1] + step * math.sin(hh))
        if scene.seg_clear(p, q):
            pts.append(q)
            h = hh
            fails = 0
        else:
            fails += 1
    return pts


def gen_wander(scene, rng):
    for _ in range(50):
        s = random_free_point(scene, rng)
        if s is None:
            return None
        n = rng.randint(100, 400)
        pts = random_walk(scene, rng, s, n)
        if len(pts) >= 100:
            return pts
    return None


def orbit_points(center, radius, a0, turns_seq, seg_angle=0.08):
    """Points on the circle, starting at angle a0, then following the signed
    turn amounts in turns_seq (e.g. [2.1, -1.3] = 2.1 turns ccw then 1.3 cw)."""
    pts = [(center[0] + radius * math.cos(a0), center[1] + radius * math.sin(a0))]
    a = a0
    for t in turns_seq:
        total = t * TAU
        n = max(2, int(math.ceil(abs(total) / seg_angle)))
        for k in range(1, n + 1):
            ang = a + total * k / n
            pts.append((center[0] + radius * math.cos(ang), center[1] + radius * math.sin(ang)))
        a += total
    return pts


def gen_wrap(scene, rng):
    n_obs = len(scene.obs)
    if n_obs == 0:
        return None
    for _ in range(200):
        o = scene.obs[rng.randrange(n_obs)]
        margin = rng.uniform(0.01, 0.12)
        radius = o.orbit_base + margin
        turns = rng.uniform(1.2, 3.5) * rng.choice((1, -1))
        if rng.random() < 0.5:
            # back and forth: part of the turns, then reverse part way
            first = turns * rng.uniform(0.3, 1.0)
            back = -math.copysign(rng.uniform(0.2, 2.5), first)
            seq = [first, back]
            if rng.random() < 0.3:
                seq.append(-back * rng.uniform(0.3, 1.2))
        else:
            seq = [turns]
        orbit = orbit_points(o.c, radius, rng.uniform(0, TAU), seq)
        if not scene.path_clear(orbit):
            continue
        # lead-in: a random walk from the orbit start, reversed
        lead = random_walk(scene, rng, orbit[0], rng.randint(3, 40))
        tail = random_walk(scene, rng, orbit[-1], rng.randint(1, 40))
        return list(reversed(lead)) + orbit[1:] + tail[1:]
    return None


def gen_retrace(scene, rng):
    """Out and back along the same points.  Variants: full retrace (closed,
    null-homotopic), partial retrace then a fresh walk, or a wrap followed by
    its exact retrace."""
    variant = rng.choice(("full", "partial", "wrap"))
    for _ in range(50):
        if variant == "wrap":
            out = gen_wrap(scene, rng)
            if out is None:
                variant = "full"
                continue
        else:
            s = random_free_point(scene, rng)
            if s is None:
                return None
            out = random_walk(scene, rng, s, rng.randint(50, 200))
            if len(out) < 10:
                continue
        if variant == "partial":
            k = rng.randint(1, len(out) - 2)
            back = list(reversed(out[k:-1]))  # back to out[k]
            more = random_walk(scene, rng, out[k], rng.randint(20, 150))
            pts = out + back + more[1:]
        else:
            pts = out + list(reversed(out[:-1]))
        if len(pts) >= 3:
            return pts, variant
    return None


# --------------------------------------------------------------------------
# checks of one tmpd topo result
# --------------------------------------------------------------------------

def check_topo_result(scene, path, res, threshold=THRESHOLD):
    """Returns a list of (check name, details) failures."""
    fails = []
    n = len(scene.obs)
    centers = [o.c for o in scene.obs]

    def fail(name, msg):
        fails.append((name, msg))

    try:
        w_rep = [float(x) for x in res["winding"]]
        taut = [(float(p[0]), float(p[1])) for p in res["taut"]]
        taut_len_rep = float(res["taut_length"])
        tw_rep = [float(x) for x in res["taut_winding"]]
        maw_rep = float(res["max_abs_winding"])
        tangled_rep = res["tangled"]
        energy_rep = float(res["energy"])
    except (KeyError, TypeError, ValueError, IndexError) as e:
        fail("output-format", f"missing/bad field: {e!r}; keys={sorted(res) if isinstance(res, dict) else type(res)}")
        return fails
    if not isinstance(tangled_rep, bool):
        fail("output-format", f"tangled is not a bool: {tangled_rep!r}")
    if len(w_rep) != n:
        fail("winding-count", f"len(winding)={len(w_rep)} != {n} obstacles")
    if len(tw_rep) != n:
        fail("taut-winding-count", f"len(taut_winding)={len(tw_rep)} != {n} obstacles")
    if len(taut) < 1:
        fail("taut-empty", "taut has no points")
        return fails

    # 1. winding of the raw path
    w_mine = [winding(path, c) for c in centers]
    for i in range(min(n, len(w_rep))):
        if not abs(w_rep[i] - w_mine[i]) <= TOL_WINDING:
            fail("winding", f"obstacle {i} {scene.obs[i]}: tmpd={w_rep[i]!r} mine={w_mine[i]!r} diff={w_rep[i]-w_mine[i]:.3e}")

    # 2. endpoints
    if not (dist(taut[0], path[0]) <= TOL_ENDPOINT):
        fail("taut-start", f"taut[0]={taut[0]} path[0]={path[0]}")
    if not (dist(taut[-1], path[-1]) <= TOL_ENDPOINT):
        fail("taut-end", f"taut[-1]={taut[-1]} path[-1]={path[-1]}")

    # 3. collision-free and within bounds
    worst = (math.inf, None, None)
    for k in range(len(taut) - 1):
        for i, o in enumerate(scene.obs):
            d = o.seg_sdf(taut[k], taut[k + 1])
            if d < worst[0]:
                worst = (d, k, i)
    if len(taut) == 1:
        for i, o in enumerate(scene.obs):
            d = o.sdf(taut[0])
            if d < worst[0]:
                worst = (d, 0, i)
    if worst[0] < -TOL_PENETRATION:
        d, k, i = worst
        fail("taut-collision", f"segment {k} {taut[k]}->{taut[min(k+1, len(taut)-1)]} enters obstacle {i} {scene.obs[i]} by {-d:.3e}")
    for k, p in enumerate(taut):
        if not (scene.lo[0] - TOL_BOUNDS <= p[0] <= scene.hi[0] + TOL_BOUNDS and
                scene.lo[1] - TOL_BOUNDS <= p[1] <= scene.hi[1] + TOL_BOUNDS):
            fail("taut-bounds", f"vertex {k} {p} outside bounds {scene.lo}..{scene.hi}")
            break

    # 4. length
    L_in = polyline_length(path)
    L_taut = polyline_length(taut)
    if not (L_taut <= L_in + TOL_LENGTH):
        fail("taut-longer", f"taut length {L_taut!r} > input length {L_in!r}")
    if not (abs(taut_len_rep - L_taut) <= TOL_LENGTH * max(1.0, L_taut)):
        fail("taut-length-field", f"taut_length={taut_len_rep!r} polyline length={L_taut!r} diff={taut_len_rep-L_taut:.3e}")

    # 5. bends lie on obstacle boundaries
    dd = [taut[0]]
    for p in taut[1:]:
        if p != dd[-1]:
            dd.append(p)
    bad_bends = []
    for k in range(1, len(dd) - 1):
        a = sub(dd[k], dd[k - 1])
        b = sub(dd[k + 1], dd[k])
        turn = math.atan2(abs(cross(a, b)), dot(a, b))
        if turn > BEND_ANGLE:
            m = min((abs(o.sdf(dd[k])) for o in scene.obs), default=math.inf)
            if m > TOL_BEND_ON_BOUNDARY:
                bad_bends.append((k, dd[k], turn, m))
    if bad_bends:
        k, p, turn, m = bad_bends[0]
        fail("bend-off-boundary", f"{len(bad_bends)} bending vertices away from obstacles; first: vertex {k} {p} turn={turn:.3e} rad, nearest boundary {m:.3e}")

    # 6. homotopy (exact crossing word)
    try:
        red, ang = loop_reduced_word(path, taut, centers)
        if red:
            fail("homotopy", f"loop path.reverse(taut) reduces to non-empty word (ray angle {ang}): {red[:12]}{' ...' if len(red) > 12 else ''} (len {len(red)})")
    except RuntimeError as e:
        fail("homotopy", str(e))

    # 7. taut winding
    tw_mine = [winding(taut, c) for c in centers]
    for i in range(min(n, len(tw_rep))):
        if not abs(tw_rep[i] - tw_mine[i]) <= TOL_WINDING:
            fail("taut-winding", f"obstacle {i}: tmpd={tw_rep[i]!r} mine={tw_mine[i]!r} diff={tw_rep[i]-tw_mine[i]:.3e}")
        if not abs(tw_mine[i] - w_mine[i]) <= TOL_WINDING_HOMOTOPY:
            fail("taut-winding-vs-winding", f"obstacle {i}: taut={tw_mine[i]!r} raw={w_mine[i]!r} diff={tw_mine[i]-w_mine[i]:.3e}")

    # 8. summary fields
    maw_mine = max((abs(x) for x in tw_mine), default=0.0)
    if not abs(maw_rep - maw_mine) <= TOL_WINDING:
        fail("max_abs_winding", f"tmpd={maw_rep!r} mine={maw_mine!r}")
    if abs(maw_rep - threshold) > 1e-9 and isinstance(tangled_rep, bool):
        if tangled_rep != (maw_rep >= threshold):
            fail("tangled", f"tangled={tangled_rep} but max_abs_winding={maw_rep!r}, threshold={threshold}")
    e_mine = math.fsum(x * x for x in w_rep)
    if not abs(energy_rep - e_mine) <= TOL_ENERGY_REL * max(1.0, abs(e_mine)):
        fail("energy", f"tmpd={energy_rep!r} sum(winding^2)={e_mine!r}")
    return fails


# --------------------------------------------------------------------------
# running the binary
# --------------------------------------------------------------------------

def run(cmd, timeout=120):
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        return p.returncode, p.stdout, p.stderr
    except subprocess.TimeoutExpired:
        return None, "", f"timeout after {timeout}s"
    except OSError as e:
        return None, "", f"could not run: {e}"


def write_json(path, obj):
    with open(path, "w") as f:
        json.dump(obj, f)


def path_json(pts):
    return {"points": [[p[0], p[1]] for p in pts]}


def short(s, n=400):
    s = s.strip()
    return s if len(s) <= n else s[:n] + " ..."


def bad_input_checks(tmpd, scene_file, scene, workdir, rng):
    """Returns list of (case, ok, detail)."""
    results = []

    def expect_error(case, path_file, scene_path=scene_file, need_stderr=True):
        rc, out, err = run([tmpd, "topo", "--scene", scene_path, "--path", path_file])
        problems = []
        if rc is None:
            problems.append(err)
        elif rc == 0:
            problems.append(f"exit code 0 (stdout: {short(out, 200)!r})")
        if "panicked at" in err or "panicked at" in out:
            problems.append(f"Rust panic: {short(err)!r}")
        if need_stderr and rc not in (None, 0) and not err.strip():
            problems.append("no message on stderr")
        results.append((case, not problems, "; ".join(problems) or f"rc={rc}, stderr={short(err, 160)!r}"))

    # straight through an obstacle (through its centre)
    if scene.obs:
        o = scene.obs[rng.randrange(len(scene.obs))]
        R = o.orbit_base + 0.05
        ang = rng.uniform(0, TAU)
        a = (o.c[0] - R * math.cos(ang), o.c[1] - R * math.sin(ang))
        b = (o.c[0] + R * math.cos(ang), o.c[1] + R * math.sin(ang))
        f = os.path.join(workdir, "bad_collide.json")
        write_json(f, path_json([a, o.c, b]))
        expect_error("collision (vertex at centre)", f)
        f = os.path.join(workdir, "bad_collide2.json")
        write_json(f, path_json([a, b]))
        expect_error("collision (segment through obstacle)", f)
    f = os.path.join(workdir, "bad_malformed.json")
    with open(f, "w") as fh:
        fh.write('{"points": [[0.1, 0.2], [0.3,')
    expect_error("malformed path JSON", f, need_stderr=False)
    f = os.path.join(workdir, "bad_empty.json")
    write_json(f, {"points": []})
    expect_error("empty path", f, need_stderr=False)
    fs = os.path.join(workdir, "bad_scene.json")
    with open(fs, "w") as fh:
        fh.write("not json at all")
    fp = os.path.join(workdir, "bad_ok_path.json")
    write_json(fp, path_json([(0.0, 0.0), (0.01, 0.0)]))
    expect_error("malformed scene JSON", fp, scene_path=fs, need_stderr=False)
    expect_error("missing path file", os.path.join(workdir, "does_not_exist.json"), need_stderr=False)
    return results


def full_check(args):
    here = os.path.dirname(os.path.abspath(__file__))
    repo = os.path.normpath(os.path.join(here, "..", "..", ".."))
    tmpd = args.tmpd or os.path.join(repo, "target", "release", "tmpd")
    if not os.path.isabs(tmpd) and os.sep in tmpd:
        # relative to the current directory if it exists there, else to the repo root
        tmpd = os.path.abspath(tmpd) if os.path.exists(tmpd) else os.path.join(repo, tmpd)
    if not (os.path.isfile(tmpd) or shutil.which(tmpd)):
        print(f"tmpd binary not found: {tmpd}")
        print("0 passed, 1 failed")
        return 1

    if args.keep:
        workdir = os.path.abspath(args.keep)
        os.makedirs(workdir, exist_ok=True)
    else:
        workdir = tempfile.mkdtemp(prefix="topo-check-")
    print(f"tmpd: {tmpd}")
    print(f"work dir: {workdir}{'' if args.keep else ' (removed at the end)'}")

    passed = 0
    failures = []  # (scene seed, kind, path file, check, detail)
    kinds_count = {}
    n_scenes = 0
    master = random.Random(args.seed)
    try:
        for si in range(args.scenes):
            k = args.seed + si
            rng = random.Random(master.randrange(1 << 62))
            scene_file = os.path.join(workdir, f"scene_{k}.json")
            cmd = [tmpd, "scene", "--seed", str(k), "--out", scene_file]
            if args.map:
                cmd += ["--map", args.map]
            rc, out, err = run(cmd)
            if rc != 0 or not os.path.exists(scene_file):
                failures.append((k, "scene", scene_file, "scene-generation", f"rc={rc} stderr={short(err)!r}"))
                continue
            try:
                with open(scene_file) as fh:
                    scene = Scene(json.load(fh))
            except Exception as e:  # noqa: BLE001
                failures.append((k, "scene", scene_file, "scene-parse", repr(e)))
                continue
            n_scenes += 1

            if si == 0 or si == args.scenes - 1:
                for case, ok, detail in bad_input_checks(tmpd, scene_file, scene, workdir, rng):
                    kind = "bad-input"
                    kinds_count[kind] = kinds_count.get(kind, 0) + 1
                    if ok:
                        passed += 1
                    else:
                        failures.append((k, kind, "-", case, detail))

            for pi in range(args.paths_per_scene):
                kind = ("wander", "wrap", "retrace")[pi % 3]
                if kind == "wander":
                    pts = gen_wander(scene, rng)
                elif kind == "wrap":
                    pts = gen_wrap(scene, rng)
                    if pts is None:
                        kind, pts = "wander(no free orbit)", gen_wander(scene, rng)
                else:
                    r = gen_retrace(scene, rng)
                    pts = None
                    if r is not None:
                        pts, variant = r
                        kind = f"retrace-{variant}"
                if pts is None:
                    print(f"  note: scene {k}: could not generate a {kind} path, skipped")
                    continue
                assert scene.path_clear(pts), "generator produced a colliding path"
                kinds_count[kind] = kinds_count.get(kind, 0) + 1
                pfile = os.path.join(workdir, f"path_{k}_{pi}_{kind}.json")
                write_json(pfile, path_json(pts))
                rc, out, err = run([tmpd, "topo", "--scene", scene_file, "--path", pfile,
                                    "--threshold", str(THRESHOLD)])
                if rc != 0:
                    failures.append((k, kind, pfile, "topo-exit", f"rc={rc} stderr={short(err)!r}"))
                    continue
                try:
                    res = json.loads(out)
                except json.JSONDecodeError as e:
                    failures.append((k, kind, pfile, "topo-json", f"{e}; stdout={short(out, 200)!r}"))
                    continue
                fl = check_topo_result(scene, pts, res)
                if fl:
                    for name, detail in fl:
                        failures.append((k, kind, pfile, name, detail))
                else:
                    passed += 1
    finally:
        if not args.keep:
            shutil.rmtree(workdir, ignore_errors=True)

    failed_paths = len({(f[0], f[2], f[3] if f[1] == "bad-input" else "") for f in failures})
    print(f"scenes: {n_scenes}/{args.scenes}; paths by kind: " +
          ", ".join(f"{kk}={v}" for kk, v in sorted(kinds_count.items())))
    if failures:
        print(f"FAILURES ({len(failures)} failed checks):")
        for k, kind, pfile, name, detail in failures:
            print(f"  scene seed {k} | {kind} | {os.path.basename(pfile)} | {name}: {detail}")
    print(f"{passed} passed, {failed_paths} failed")
    return 1 if failures else 0


# --------------------------------------------------------------------------
# self-test
# --------------------------------------------------------------------------

def self_test():
    ok = True
    n_checks = 0

    def expect(cond, msg):
        nonlocal ok, n_checks
        n_checks += 1
        if not cond:
            ok = False
            print("SELF-TEST FAIL:", msg)

    def close(a, b, tol=1e-12):
        return abs(a - b) <= tol

    # segment-circle
    c = Circle((0, 0), 1.0)
    expect(close(c.seg_sdf((-2, 2), (2, 2)), 1.0), "circle above")
    expect(close(c.seg_sdf((-2, 0), (2, 0)), -1.0), "circle through centre")
    expect(close(c.seg_sdf((2, 0), (3, 0)), 1.0), "circle endpoint nearest")
    expect(close(c.seg_sdf((0.5, 0), (0.5, 0)), -0.5), "circle degenerate segment")

    # segment-box: hand cases
    b = Box((0, 0), (1.0, 0.5))
    expect(close(b.seg_sdf((-3, 0), (3, 0)), -0.5), "box horizontal through centre")
    expect(close(b.seg_sdf((0, -3), (0, 3)), -0.5), "box vertical through centre")
    expect(close(b.seg_sdf((-3, 1.5), (3, 1.5)), 1.0), "box above")
    # segment passing near a corner: x + y = 2.5 line, corner (1,0.5) at distance 1/sqrt2
    expect(close(b.seg_sdf((0, 2.5), (2.5, 0)), 1.0 / math.sqrt(2)), "box corner distance")
    expect(close(b.seg_sdf((0.2, 0.1), (0.3, 0.1)), -0.4), "box inside segment")
    # segment sdf vs brute force: dense sampling + golden-section refinement
    # of the (convex) sdf along the segment
    def brute_min(o, a, q, N=200):
        f = lambda t: o.sdf((a[0] + (q[0] - a[0]) * t, a[1] + (q[1] - a[1]) * t))
        i = min(range(N + 1), key=lambda i: f(i / N))
        lo, hi = max(0.0, (i - 1) / N), min(1.0, (i + 1) / N)
        g = (math.sqrt(5) - 1) / 2
        for _ in range(100):
            m1, m2 = hi - g * (hi - lo), lo + g * (hi - lo)
            if f(m1) < f(m2):
                hi = m2
            else:
                lo = m1
        return min(f(i / N), f(0.5 * (lo + hi)))

    rng = random.Random(12345)
    worst = 0.0
    for it in range(3000):
        if it % 2:
            o = Box((rng.uniform(-1, 1), rng.uniform(-1, 1)), (rng.uniform(0.01, 0.6), rng.uniform(0.01, 0.6)))
        else:
            o = Circle((rng.uniform(-1, 1), rng.uniform(-1, 1)), rng.uniform(0.01, 0.6))
        a = (rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5))
        u = rng.random()
        if u < 0.2:
            q = (a[0] + rng.uniform(-0.3, 0.3), a[1])  # axis aligned
        elif u < 0.4:
            q = (a[0], a[1] + rng.uniform(-0.3, 0.3))
        elif u < 0.6:
            q = (a[0] + rng.uniform(-0.1, 0.1), a[1] + rng.uniform(-0.1, 0.1))  # short
        else:
            q = (rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5))
        exact = o.seg_sdf(a, q)
        ref = brute_min(o, a, q)
        worst = max(worst, abs(exact - ref))
        if abs(exact - ref) > 1e-9:
            expect(False, f"seg_sdf mismatch {o} {a}->{q}: exact={exact!r} brute={ref!r}")
            break
    expect(True, "seg_sdf brute force")

    # winding
    loop_ccw = orbit_points((0, 0), 2.0, 0.3, [1.0])
    loop_cw = orbit_points((0, 0), 2.0, 0.3, [-1.0])
    expect(close(winding(loop_ccw, (0, 0)), 1.0, 1e-12), f"ccw loop winding {winding(loop_ccw, (0, 0))}")
    expect(close(winding(loop_cw, (0, 0)), -1.0, 1e-12), "cw loop winding")
    expect(close(winding(loop_ccw, (5, 0)), 0.0, 1e-12), "outside point winding")
    half = orbit_points((0, 0), 2.0, 0.0, [0.5])
    expect(close(winding(half, (0, 0)), 0.5, 1e-12), "half loop winding")
    two = orbit_points((0, 0), 2.0, 0.0, [2.25, -0.5])
    expect(close(winding(two, (0, 0)), 1.75, 1e-12), "back-and-forth winding")

    # crossing words
    centers = [(0.0, 0.0)]
    w = reduce_word(crossing_word(loop_ccw, centers, RAY_ANGLE))
    expect(w == [(0, 1)], f"ccw loop word {w}")
    w = reduce_word(crossing_word(loop_cw, centers, RAY_ANGLE))
    expect(w == [(0, -1)], f"cw loop word {w}")
    w = reduce_word(crossing_word(loop_ccw + list(reversed(loop_ccw))[1:], centers, RAY_ANGLE))
    expect(w == [], f"loop + reverse word {w}")
    w = reduce_word(crossing_word(two, centers, RAY_ANGLE))
    expect(len(w) == 2 and all(g == (0, 1) for g in w), f"1.75 turn word {w}")

    # commutator loop around two points: windings 0, word non-trivial
    A, B = (-1.0, 0.0), (1.0, 0.0)
    base = (0.0, -3.0)

    def lasso(center, sign):
        start = (center[0], center[1] - 0.5)
        ring = orbit_points(center, 0.5, -math.pi / 2, [sign])
        return [base, start] + ring[1:] + [base]

    comm = []
    for seg in (lasso(A, 1), lasso(B, 1), lasso(A, -1), lasso(B, -1)):
        comm = comm + (seg if not comm else seg[1:])
    expect(close(winding(comm, A), 0.0, 1e-12) and close(winding(comm, B), 0.0, 1e-12), "commutator windings")
    w = reduce_word(crossing_word(comm, [A, B], RAY_ANGLE))
    expect(len(w) == 4, f"commutator word {w}")
    expect(reduce_word(w + inverse_word(w)) == [], "w w^-1 reduces to empty")

    # generators + checker on a synthetic scene
    scene = Scene({"bounds": {"min": [-1, -1], "max": [1, 1]},
                   "obstacles": [{"type": "circle", "center": [0.0, 0.0], "radius": 0.2},
                                 {"type": "box", "center": [0.5, 0.5], "half_extents": [0.1, 0.15], "fixed": True},
                                 {"type": "circle", "center": [-0.5, 0.4], "radius": 0.12}]})
    rng = random.Random(7)
    for kind, gen in (("wander", gen_wander), ("wrap", gen_wrap)):
        for _ in range(5):
            pts = gen(scene, rng)
            expect(pts is not None and scene.path_clear(pts), f"{kind} path generated and clear")
            if kind == "wander" and pts:
                expect(100 <= len(pts) <= 400, f"wander length {len(pts)}")
            if kind == "wrap" and pts:
                expect(max(abs(winding(pts, o.c)) for o in scene.obs) > 0.7, "wrap path winds")
    for _ in range(6):
        r = gen_retrace(scene, rng)
        expect(r is not None and scene.path_clear(r[0]), "retrace path generated and clear")
        if r and r[1] in ("full", "wrap"):
            red = reduce_word(crossing_word(r[0], [o.c for o in scene.obs], RAY_ANGLE))
            expect(red == [], f"full retrace is null-homotopic ({r[1]})")

    def fake_result(path, taut):
        w = [winding(path, o.c) for o in scene.obs]
        tw = [winding(taut, o.c) for o in scene.obs]
        m = max(abs(x) for x in tw)
        return {"winding": w, "taut": [list(p) for p in taut], "taut_length": polyline_length(taut),
                "taut_winding": tw, "max_abs_winding": m, "tangled": m >= THRESHOLD,
                "energy": sum(x * x for x in w)}

    # correct answer: straight segment between endpoints that sees each other
    p = [(-0.9, -0.9), (-0.5, -0.8), (-0.3, -0.9), (0.3, -0.85), (0.9, -0.9)]
    res = fake_result(p, [p[0], p[-1]])
    expect(check_topo_result(scene, p, res) == [], f"straight taut accepted: {check_topo_result(scene, p, res)}")
    # taut = input: must fail the bend check only
    names = {n for n, _ in check_topo_result(scene, p, fake_result(p, p))}
    expect(names == {"bend-off-boundary"}, f"taut=input flagged {names}")
    # wrong homotopy: orbit around circle 0, then claim taut is the chord
    orb = orbit_points((0, 0), 0.3, 0.0, [1.0])
    # endpoints are the same point -> taut of a loop around the obstacle is not a point
    names = {n for n, _ in check_topo_result(scene, orb, fake_result(orb, [orb[0], orb[-1]]))}
    expect("homotopy" in names, f"wrong homotopy detected: {names}")
    # correct taut of the loop: hugging the circle (polygon on the boundary)
    hug = [orb[0]] + [(0.2 * math.cos(a), 0.2 * math.sin(a)) for a in
                      [math.acos(0.2 / 0.3) + k * (TAU - 2 * math.acos(0.2 / 0.3)) / 400 for k in range(401)]] + [orb[-1]]
    names = {n for n, _ in check_topo_result(scene, orb, fake_result(orb, hug))}
    expect(names == set(), f"hugging taut of loop flagged {names}")
    # tampered fields
    res = fake_result(p, [p[0], p[-1]])
    res["energy"] += 1e-3
    res["tangled"] = not res["tangled"]
    res["winding"][1] += 1e-6
    names = {n for n, _ in check_topo_result(scene, p, res)}
    expect({"energy", "tangled", "winding"} <= names, f"tampered fields flagged {names}")
    # colliding taut
    res = fake_result(p, [p[0], (0.0, 0.0), p[-1]])
    names = {n for n, _ in check_topo_result(scene, p, res)}
    expect("taut-collision" in names, f"colliding taut flagged {names}")

    print(f"self-test: {n_checks} checks, {'all passed' if ok else 'FAILURES'} "
          f"(seg_sdf worst |exact - brute force| {worst:.2e})")
    return 0 if ok else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tmpd", help="path to the tmpd binary (default: <repo>/target/release/tmpd)")
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--paths-per-scene", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--map", default=None, help="passed to `tmpd scene --map` (e.g. dense2d)")
    ap.add_argument("--keep", metavar="DIR", help="keep generated scenes/paths in DIR")
    ap.add_argument("--self-test", action="store_true", help="test the geometry helpers only (no binary)")
    args = ap.parse_args()
    if args.self_test:
        return self_test()
    return full_check(args)


if __name__ == "__main__":
    sys.exit(main())
