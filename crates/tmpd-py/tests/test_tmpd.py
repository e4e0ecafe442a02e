"""Tests of the Python package: the same answers as the command line, typed errors, the GIL."""

import json
import math
import os
import shutil
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

import tmpd

ROOT = Path(__file__).resolve().parents[3]
POST = '{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "circle", "center": [0, 0], "radius": 0.2}]}'


def cli() -> str:
    """The `tmpd` binary: $TMPD_BIN, else one cargo built in this checkout."""
    for c in [os.environ.get("TMPD_BIN"), ROOT / "target/debug/tmpd", ROOT / "target/release/tmpd", shutil.which("tmpd")]:
        if c and Path(c).is_file():
            return str(c)
    pytest.fail("no tmpd binary: build it (cargo build) or set TMPD_BIN")


def corners(scene: "tmpd.Scene", r: float = 0.05):
    """A free point near the lower-left corner and one near the upper-right (grid scan)."""
    grid = [(-0.9 + 0.05 * i, -0.9 + 0.05 * j) for i in range(8) for j in range(8)]
    a = next(p for p in grid if scene.is_free(p, r))
    b = next((-x, -y) for (x, y) in grid if scene.is_free((-x, -y), r))
    return a, b


def wound(turns: float = 0.8, n: int = 80) -> np.ndarray:
    """A history winding `turns` counter-clockwise around the post at radius 0.5."""
    t = 2 * math.pi * turns * np.arange(n + 1) / n
    return 0.5 * np.stack([np.cos(t), np.sin(t)], axis=1)


def test_scenes_round_trip_through_json_text_and_files(tmp_path):
    s = tmpd.Scene.random(seed=3)
    assert len(s) == len(s.obstacles) > 0
    text = s.to_json()
    again = tmpd.Scene.from_json(text)
    assert again.to_json() == text
    f = tmp_path / "scene.json"
    f.write_text(text)
    assert tmpd.Scene.from_json(f).to_json() == text
    assert tmpd.Scene.from_json(str(f)).obstacles == s.obstacles
    assert s.bounds == ((-1.0, -1.0), (1.0, 1.0))
    assert {o["type"] for o in s.obstacles} <= {"circle", "box"}
    # The same scene as the command line's `tmpd scene --seed 3`.
    out = subprocess.run([cli(), "scene", "--seed", "3"], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == json.loads(text)


def test_winding_and_taut_tether_equal_the_command_lines(tmp_path):
    scene_file, path_file = tmp_path / "s.json", tmp_path / "p.json"
    scene = tmpd.Scene.random(seed=5)
    scene_file.write_text(scene.to_json())
    # A path through free space: Topo-VG's from one free point to another, then back halfway.
    r = tmpd.plan(scene, *corners(scene, 0.02), planner="topo-vg", robot_radius=0.02)
    path = np.concatenate([r.path, r.path[::-1][1 : len(r.path) // 2]])
    path_file.write_text(json.dumps({"points": path.tolist()}))
    out = subprocess.run([cli(), "topo", "--scene", str(scene_file), "--path", str(path_file)], capture_output=True, text=True, check=True)
    want = json.loads(out.stdout)
    np.testing.assert_array_equal(tmpd.winding(scene, path), want["winding"])
    np.testing.assert_array_equal(tmpd.taut_tether(scene, path), np.asarray(want["taut"]))
    assert tmpd.energy(scene, path) == pytest.approx(want["energy"], rel=1e-12)
    got = tmpd.topo(scene, path)
    assert got["taut_length"] == want["taut_length"] and got["tangled"] == want["tangled"]


def test_homotopy_keys_tell_classes_apart_and_hash():
    scene = tmpd.Scene.from_json(POST)
    above = np.array([[-0.5, 0.0], [0.0, 0.5], [0.5, 0.0]])
    above2 = np.array([[-0.5, 0.0], [-0.3, 0.6], [0.3, 0.7], [0.5, 0.0]])
    below = np.array([[-0.5, 0.0], [0.0, -0.5], [0.5, 0.0]])
    k1, k2, k3 = (tmpd.homotopy_key(scene, p) for p in (above, above2, below))
    assert k1 == k2 and hash(k1) == hash(k2) and k1 != k3
    assert len({k1, k2, k3}) == 2


def test_a_tether_state_follows_the_robot():
    scene = tmpd.Scene.from_json(POST)
    hist = wound(0.8)
    t = tmpd.TetherState(scene, hist[0])
    t.append(hist[1:40])
    before = t.copy()
    t.append(hist[40:])
    assert before.end == tuple(hist[39]) and t.end == tuple(hist[-1])
    np.testing.assert_allclose(t.winding(), tmpd.winding(scene, hist), atol=1e-12)
    assert t.winding()[0] == pytest.approx(0.8, abs=1e-9)
    np.testing.assert_array_equal(t.taut(), tmpd.taut_tether(scene, hist))
    assert t.length() == pytest.approx(float(np.sum(np.linalg.norm(np.diff(t.taut(), axis=0), axis=1))))
    np.testing.assert_array_equal(t.history(), hist)
    assert t.homotopy_key() == tmpd.TetherState.from_path(scene, hist).homotopy_key()
    assert not t.is_tangled() and t.max_abs_winding() < 0.95


def test_a_tethered_plan_takes_the_longer_class_where_the_shortest_path_tangles():
    scene = tmpd.Scene.from_json(POST)
    hist = wound(0.8)
    start, goal = hist[-1], (0.5, 0.05)
    free = tmpd.plan(scene, start, goal, planner="topo-vg")
    after = tmpd.TetherState.from_path(scene, hist)
    after.append(free.path)
    assert after.is_tangled(), "the shortest path winds the tether past the threshold"
    for planner in ["topo-vg", "topo-astar", "topo-rrt"]:
        r = tmpd.plan(scene, start, goal, planner=planner, tether=hist, seed=1)
        assert r.planner == planner and r.tangle_free and r.max_abs_winding < 0.95
        assert np.allclose(r.path[0], start) and np.allclose(r.path[-1], goal)
        assert r.path.shape[1] == 2 and r.path.dtype == np.float64
        assert r.stats["iterations"] > 0 and r.time_s >= 0
    # A TetherState works as the tether too, and the shortest tangle-free path is longer.
    vg = tmpd.plan(scene, start, goal, planner="topo-vg", tether=tmpd.TetherState.from_path(scene, hist))
    length = lambda p: float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    assert length(vg.path) > length(free.path) + 0.1


def test_the_capstan_veto_keeps_the_tether_sliding():
    # Over the top of the post, round its right side to below it; the short way on to the
    # lower left wraps the post by ~175 degrees: e^{0.3 theta} ~ 2.5, under the winding threshold.
    scene = tmpd.Scene.from_json(POST)
    hist = np.array([[-0.6, 0.0], [-0.3, 0.35], [0.3, 0.35], [0.5, 0.0], [0.3, -0.35]])
    start, goal = hist[-1], (-0.3, -0.35)
    veto = {"mu": 0.3, "max_ratio": 2.0}
    for planner in ["topo-vg", "topo-astar", "topo-rrt"]:
        free = tmpd.plan(scene, start, goal, planner=planner, tether=hist, seed=1)
        assert free.tangle_free and free.capstan_ratio is None, "reported under a capstan setting only"
        r = tmpd.plan(scene, start, goal, planner=planner, tether=hist, seed=1, capstan=veto)
        assert r.slides is True and r.capstan_ratio < 2.0 and r.max_capstan_ratio_along < 2.0, planner
        assert np.allclose(r.path[-1], goal)
    short = tmpd.plan(scene, start, goal, planner="topo-vg", tether=hist)
    after = tmpd.TetherState.from_path(scene, hist)
    after.append(short.path)
    assert after.capstan_ratio(0.3) > 2.0, "without it the shortest path snags"
    r = tmpd.plan(scene, start, goal, planner="tmpd", tether=hist, backend={"capstan": veto})
    assert r.capstan_ratio is not None and r.slides == (r.max_capstan_ratio_along < 2.0)
    with pytest.raises(tmpd.InvalidInput, match="capstan.max_ratio"):
        tmpd.plan(scene, start, goal, planner="topo-vg", tether=hist, capstan={"mu": 0.3, "max_ratio": 0.5})


def test_every_planner_of_the_registry_plans_on_the_shipped_model():
    scene = tmpd.Scene.random(seed=1)
    names = tmpd.planners()
    paper = {"mpd-paper", "tmpd-paper"}
    assert set(names) == {"topo-astar", "topo-rrt", "mpd", "tmpd", "rrt-connect", "topo-vg"} | paper
    start, goal = corners(scene)
    for name in names:
        p = tmpd.Planner(name)
        try:
            r = p.plan(scene, start, goal, seed=2)
        except tmpd.PlanningFailed as e:
            # The paper's protocol draws one batch with no repair: it may honestly find no
            # collision-free sample, which is a typed failure that says so.
            assert name in paper and "collision-free" in str(e), (name, e)
            continue
        assert np.allclose(r.path[0], start) and np.allclose(r.path[-1], goal), name
        assert isinstance(r.stats, dict) and r.taut_length > 0
        assert p.settings and p.name == name
    r = tmpd.plan(scene, start, goal, planner="tmpd", candidates="diffusion+topo-vg", backend={"tether_length": 4.0})
    assert r.stats["topo_vg_candidates"] >= 1 and r.within_tether_length is True
    # The network on the fast convolutions plans too (a valid path, not necessarily the same).
    r = tmpd.plan(scene, start, goal, planner="mpd", fast_kernels=True)
    assert np.allclose(r.path[0], start) and np.allclose(r.path[-1], goal)


def test_the_same_seed_gives_the_same_path():
    scene = tmpd.Scene.random(seed=2)
    a = tmpd.plan(scene, *corners(scene), planner="topo-rrt", seed=7)
    b = tmpd.plan(scene, *corners(scene), planner="topo-rrt", seed=7)
    np.testing.assert_array_equal(a.path, b.path)


def test_bad_input_raises_typed_errors_that_name_the_field(tmp_path):
    with pytest.raises(tmpd.InvalidInput, match="obstacles"):
        tmpd.Scene.from_json('{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": 3}')
    with pytest.raises(ValueError, match="unknown field"):
        tmpd.Scene.from_json('{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [], "colour": 1}')
    with pytest.raises(tmpd.InvalidInput, match="invalid scene JSON"):
        tmpd.Scene.from_json("{not json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "circle", "center": [0, 0], "radius": -1}]}')
    with pytest.raises(tmpd.InvalidInput, match=r"bad\.json.*radius|radius.*bad\.json"):
        tmpd.Scene.from_json(bad)
    with pytest.raises(tmpd.InvalidInput, match="cannot read scene file"):
        tmpd.Scene.from_json(tmp_path / "missing.json")
    scene = tmpd.Scene.from_json(POST)
    with pytest.raises(tmpd.InvalidInput, match=r"points\[1\] is not a finite point"):
        tmpd.winding(scene, [[0.5, 0.5], [math.nan, 0.0]])
    with pytest.raises(tmpd.InvalidInput, match="shape"):
        tmpd.winding(scene, [1.0, 2.0, 3.0])
    with pytest.raises(tmpd.InvalidInput, match=r"the start \(0, 0\) is in collision"):
        tmpd.plan(scene, (0.0, 0.0), (0.5, 0.5), planner="topo-vg")
    with pytest.raises(tmpd.InvalidInput, match="unknown planner"):
        tmpd.plan(scene, (-0.5, -0.5), (0.5, 0.5), planner="a-star")
    with pytest.raises(tmpd.InvalidInput, match="resolutio"):
        tmpd.plan(scene, (-0.5, -0.5), (0.5, 0.5), planner="topo-astar", resolutio=0.01)
    with pytest.raises(tmpd.InvalidInput, match="resolution"):
        tmpd.plan(scene, (-0.5, -0.5), (0.5, 0.5), planner="topo-astar", resolution=-1.0)
    with pytest.raises(tmpd.InvalidInput, match="not at the start"):
        tmpd.plan(scene, (-0.5, -0.5), (0.5, 0.5), planner="topo-vg", tether=[[-0.6, -0.6], [-0.6, -0.5]])
    model = tmp_path / "model.safetensors"
    model.write_bytes(b"not a model")
    (tmp_path / "model.json").write_text("{}")
    with pytest.raises(tmpd.InvalidInput, match="model"):
        tmpd.Planner("tmpd", model=model)
    with pytest.raises(tmpd.InvalidInput, match="cannot read model file"):
        tmpd.Planner("mpd", model=tmp_path / "none.safetensors")


def test_no_path_raises_planning_failed_with_the_cause():
    walled = {"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [
        {"type": "box", "center": [0.7, 0.5], "half_extents": [0.02, 0.22]},
        {"type": "box", "center": [0.3, 0.5], "half_extents": [0.02, 0.22]},
        {"type": "box", "center": [0.5, 0.7], "half_extents": [0.22, 0.02]},
        {"type": "box", "center": [0.5, 0.3], "half_extents": [0.22, 0.02]}]}
    scene = tmpd.Scene.from_json(json.dumps(walled))
    with pytest.raises(tmpd.PlanningFailed) as e:
        tmpd.plan(scene, (-0.5, -0.5), (0.5, 0.5), planner="topo-vg")
    assert e.value.cause == "search_exhausted" and isinstance(e.value, tmpd.TmpdError)
    assert e.value.states >= 0 and "expanded" in e.value.fields
    with pytest.raises(tmpd.PlanningFailed) as e:
        tmpd.plan(scene, (-0.5, -0.5), (0.5, 0.5), planner="mpd", sampler={"retries": 0})
    assert e.value.cause == "no_free_sample" and e.value.batches == 1
    # A tether already longer than the budget.
    post = tmpd.Scene.from_json(POST)
    with pytest.raises(tmpd.PlanningFailed) as e:
        tmpd.plan(post, wound()[-1], (0.5, 0.05), planner="topo-vg", tether=wound(), tether_length=0.5)
    assert e.value.cause == "tether_too_long" and e.value.limit == 0.5


def test_the_gil_is_released_while_a_plan_runs():
    # Another Python thread makes progress while a plan is in flight: with the GIL held for the
    # whole call it could not run a single bytecode until the call returned.
    scene = tmpd.Scene.random(seed=4)
    start, goal = corners(scene)
    planner = tmpd.Planner("tmpd")
    planner.plan(scene, start, goal)  # load the model first
    inside = threading.Event()
    result = {}

    def work():
        inside.set()
        result["r"] = planner.plan(scene, start, goal, seed=1)

    t = threading.Thread(target=work)
    t.start()
    inside.wait()
    progress = 0
    while t.is_alive():
        progress += 1
    t.join()
    assert result["r"].path.shape[1] == 2
    assert progress > 10_000, f"the main thread ran only {progress} iterations during the plan"


def test_the_cable_settles_in_the_tether_models_class():
    scene = tmpd.Scene.from_json(POST)
    hist = wound(0.8, 60)
    r = tmpd.simulate_cable(scene, hist, particles=80)
    assert r["agrees"] is True and r["particles"] == 80
    assert r["cable"].shape == (80, 2)
    np.testing.assert_allclose(r["cable"][0], hist[0], atol=1e-9)
    with pytest.raises(tmpd.InvalidInput, match="cable config"):
        tmpd.simulate_cable(scene, hist, particle=3)


def test_a_lifelong_trial_runs_from_python():
    scene = tmpd.Scene.random(seed=1)
    anchor, goals = tmpd.sample_trial(scene, seed=1)
    assert anchor.shape == (2,) and goals.shape == (5, 2)
    again = tmpd.sample_trial(scene, seed=1)
    np.testing.assert_array_equal(again[1], goals)
    tether = tmpd.TetherState(scene, anchor)
    planner = tmpd.Planner("topo-vg")
    for k, goal in enumerate(goals):
        r = planner.plan(scene, tether.end, goal, tether=tether, seed=k)
        tether.append(r.path)
        assert r.tangle_free and np.allclose(tether.end, goal)
    assert not tether.is_tangled()
    with pytest.raises(tmpd.InvalidInput):
        tmpd.TetherState(scene, (5.0, 5.0))  # an anchor outside the bounds


def test_the_docstring_examples_run():
    import doctest

    assert doctest.testmod(tmpd).failed == 0
