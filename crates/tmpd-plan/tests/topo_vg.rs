//! Topo-VG, the optimal tangle-free planner, against closed forms and the other planners.
#![allow(clippy::unwrap_used, missing_docs)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::sync::Arc;
use tmpd_geom::{
    Bounds, Obstacle, Scene, SceneGenConfig, TrialConfig, Vec2, base_map, polyline_length, random_scene, sample_trial,
};
use tmpd_plan::{PlanError, PlanRequest, Planner, StopCondition, TopoAstar, TopoAstarConfig, TopoVg, TopoVgConfig};
use tmpd_topo::{FreeSpace, TetherState};

fn plan(scene: &Scene, r: f64, start: Vec2, goal: Vec2, tether: Option<&TetherState>) -> Result<Vec<Vec2>, PlanError> {
    let req = PlanRequest { scene, robot_radius: r, start, goal, tether };
    TopoVg::default().plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(0)).map(|o| o.path)
}

/// The shortest path from `s` to `g` round one circle of radius `rho` about `c` that blocks the
/// straight line: two tangents and the arc between their touching points.
fn around(c: Vec2, rho: f64, s: Vec2, g: Vec2) -> f64 {
    let (ds, dg) = (s.dist(c), g.dist(c));
    let between = ((s - c).dot(g - c) / (ds * dg)).clamp(-1.0, 1.0).acos();
    let arc = between - (rho / ds).acos() - (rho / dg).acos();
    (ds * ds - rho * rho).sqrt() + (dg * dg - rho * rho).sqrt() + rho * arc
}

fn assert_clear(scene: &Scene, path: &[Vec2], r: f64) {
    for (i, w) in path.windows(2).enumerate() {
        assert!(scene.segment_is_free(w[0], w[1], r), "segment {i} {w:?} collides at {r}");
    }
}

#[test]
fn the_path_round_one_circle_has_the_closed_form_length() {
    let (c, big, r) = (Vec2::new(0.0, 0.0), 0.3, 0.05);
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(c, big)]);
    let (s, g) = (Vec2::new(-0.7, 0.0), Vec2::new(0.7, 0.0));
    let path = plan(&scene, r, s, g, None).unwrap();
    assert_clear(&scene, &path, r);
    let want = around(c, big + r, s, g);
    let got = polyline_length(&path);
    // The drawn arc is its circumscribed polygon: at most tan(δ/2)/(δ/2) − 1 ≈ 2e-4 longer.
    assert!(got >= want - 1e-9 && got <= want * (1.0 + 3e-4), "{got} vs {want}");
}

#[test]
fn a_box_corner_is_rounded_by_the_robot_radius() {
    let r = 0.1;
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::rect(Vec2::new(0.0, 0.0), Vec2::new(0.2, 0.2))]);
    let (s, g) = (Vec2::new(-0.5, 0.0), Vec2::new(0.0, 0.5));
    let path = plan(&scene, r, s, g, None).unwrap();
    assert_clear(&scene, &path, r);
    // Round the quarter circle of radius r at the corner (−0.2, 0.2), not the sharp corner.
    let want = around(Vec2::new(-0.2, 0.2), r, s, g);
    let got = polyline_length(&path);
    assert!(got >= want - 1e-9 && got <= want * (1.0 + 3e-4), "{got} vs {want}");
}

#[test]
fn a_history_wound_past_half_way_takes_the_longer_class_that_unwinds() {
    // The history winds 0.8 turns round the post; the short way on to the goal would continue the
    // wrap past the threshold, so the optimum is the shortest path of the other class.
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let hist: Vec<Vec2> =
        (0..=80).map(|i| 2.0 * PI * 0.8 * i as f64 / 80.0).map(|t| Vec2::new(t.cos(), t.sin()) * 0.5).collect();
    let tether = TetherState::from_path(space, &hist).unwrap();
    let goal = Vec2::new(0.5, 0.05);
    let free = plan(&scene, 0.05, tether.end(), goal, None).unwrap();
    let mut after_free = tether.clone();
    after_free.extend(&free).unwrap();
    assert!(after_free.is_tangled(0.95), "the geometric shortest path tangles: {}", after_free.max_abs_winding());
    let path = plan(&scene, 0.05, tether.end(), goal, Some(&tether)).unwrap();
    assert_clear(&scene, &path, 0.05);
    let mut after = tether.clone();
    after.extend(&path).unwrap();
    assert!(!after.is_tangled(0.95), "{}", after.max_abs_winding());
    assert!(polyline_length(&path) > polyline_length(&free) + 0.1, "it is the longer class");
}

#[test]
fn an_unreachable_goal_is_a_typed_error() {
    let g = Vec2::new(0.5, 0.5);
    let walls = [(0.2, 0.0, 0.02, 0.22), (-0.2, 0.0, 0.02, 0.22), (0.0, 0.2, 0.22, 0.02), (0.0, -0.2, 0.22, 0.02)];
    let obstacles = walls.iter().map(|&(dx, dy, hx, hy)| Obstacle::rect(g + Vec2::new(dx, dy), Vec2::new(hx, hy)));
    let scene = Scene::new(Bounds::square(1.0), obstacles.collect());
    let e = plan(&scene, 0.05, Vec2::new(-0.5, -0.5), g, None).unwrap_err();
    assert!(matches!(e, PlanError::SearchExhausted { .. }), "{e}");
}

#[test]
fn it_is_never_longer_than_a_fine_lattice_topo_astar_on_benchmark_steps() {
    let base = base_map("dense2d").unwrap();
    let mut checked = 0;
    for seed in 0..4u64 {
        let scene = random_scene(&base, &SceneGenConfig::default(), seed);
        let trial = sample_trial(&scene, &TrialConfig::default(), seed).unwrap();
        let space = Arc::new(FreeSpace::new(&scene).unwrap());
        let mut tether = TetherState::new(space, trial.anchor).unwrap();
        let mut vg = TopoVg::default();
        let mut astar = TopoAstar::new(TopoAstarConfig { resolution: 0.005, ..TopoAstarConfig::default() });
        for &goal in &trial.waypoints[..2] {
            let req =
                PlanRequest { scene: &scene, robot_radius: 0.05, start: tether.end(), goal, tether: Some(&tether) };
            let stop = StopCondition::time(30.0);
            let opt = vg.plan(&req, &stop, &mut ChaCha8Rng::seed_from_u64(0)).unwrap().path;
            assert_clear(&scene, &opt, 0.05);
            if let Ok(a) = astar.plan(&req, &stop, &mut ChaCha8Rng::seed_from_u64(0)) {
                let (lo, hi) = (polyline_length(&opt), polyline_length(&a.path));
                assert!(lo <= hi * (1.0 + 1e-3), "seed {seed}: topo-vg {lo} > topo-astar {hi}");
                // An 8-connected lattice path is at most 1/cos(22.5°) ≈ 8.2 % longer than the
                // straight lines it follows, plus the lattice spacing at each end.
                assert!(hi <= lo * 1.09 + 0.02, "seed {seed}: topo-astar {hi} far from topo-vg {lo}");
                checked += 1;
            }
            let mut after = tether.clone();
            after.extend(&opt).unwrap();
            assert!(!after.is_tangled(0.95));
            tether = after;
        }
    }
    assert!(checked >= 6, "only {checked} steps compared");
}

#[test]
fn under_along_the_optimum_never_winds_past_the_threshold_mid_step() {
    // A history wound 0.9 turns: going on round the post and back would be refused under `along`.
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let hist: Vec<Vec2> =
        (0..=90).map(|i| 2.0 * PI * 0.9 * i as f64 / 90.0).map(|t| Vec2::new(t.cos(), t.sin()) * 0.5).collect();
    let tether = TetherState::from_path(space, &hist).unwrap();
    let goal = Vec2::new(0.6, -0.3);
    let req = PlanRequest { scene: &scene, robot_radius: 0.05, start: tether.end(), goal, tether: Some(&tether) };
    let cfg = tmpd_plan::TopoVgConfig { veto: tmpd_topo::VetoMode::Along, ..Default::default() };
    let path = TopoVg::new(cfg).plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(0)).unwrap().path;
    let along = tmpd_topo::max_abs_winding_along(tether.winding(), &path, &[Vec2::new(0.0, 0.0)]);
    assert!(along < 0.95, "{along}");
    let end = TopoVg::default().plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(0)).unwrap().path;
    assert!(polyline_length(&end) <= polyline_length(&path) + 1e-9, "the end veto is the weaker constraint");
}

#[test]
fn the_k_best_classes_come_shortest_first_in_distinct_classes() {
    // Round one post: over it (the shorter, the goal being a little above) and under it. Those are
    // the only tangle-free classes (any loop more winds the tether past the threshold), so asking
    // for three gives two.
    let (c, big, r) = (Vec2::new(0.0, 0.0), 0.3, 0.05);
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(c, big)]);
    let (s, g) = (Vec2::new(-0.7, 0.0), Vec2::new(0.7, 0.1));
    let req = PlanRequest { scene: &scene, robot_radius: r, start: s, goal: g, tether: None };
    let stop = StopCondition::time(30.0);
    let classes = TopoVg::default().plan_classes(&req, &stop, 3).unwrap();
    assert_eq!(classes.len(), 2);
    let lengths: Vec<f64> = classes.iter().map(|o| polyline_length(&o.path)).collect();
    assert!(lengths.windows(2).all(|w| w[0] <= w[1] + 1e-12), "{lengths:?}");
    let first = TopoVg::default().plan(&req, &stop, &mut ChaCha8Rng::seed_from_u64(0)).unwrap().path;
    assert_eq!(classes[0].path, first, "the first class is the plan");
    let windings: Vec<f64> = classes.iter().map(|o| tmpd_topo::winding_number(&o.path, c)).collect();
    for (i, a) in windings.iter().enumerate() {
        for b in &windings[i + 1..] {
            assert!((a - b).abs() > 0.5, "distinct classes: {windings:?}");
        }
        assert!(a.abs() < 0.95, "each is tangle-free");
    }
    for o in &classes {
        assert_clear(&scene, &o.path, r);
    }
}

/// A post with a tether wrapped half round it over the top (anchor left, robot right) and a goal
/// below-left: the short way on, under the post, wraps the tether on round it (|W| 0.91, allowed)
/// and pulls it out to ~2.7; going back over the top unwinds it.
fn wrapped_post() -> (Scene, TetherState, Vec2) {
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.3)]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let hist: Vec<Vec2> =
        (0..=40).map(|i| PI * (1.0 - i as f64 / 40.0)).map(|t| Vec2::new(t.cos(), t.sin()) * 0.8).collect();
    (scene, TetherState::from_path(space, &hist).unwrap(), Vec2::new(-0.6, -0.4))
}

#[test]
fn a_tether_length_budget_forces_the_detour_that_unwinds() {
    let (scene, tether, goal) = wrapped_post();
    let req = PlanRequest { scene: &scene, robot_radius: 0.05, start: tether.end(), goal, tether: Some(&tether) };
    let stop = StopCondition::time(30.0);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let free = TopoVg::default().plan(&req, &stop, &mut rng).unwrap().path;
    let free_longest = tether.max_taut_length_along(&free).unwrap();
    let start_length = tether.taut_length();
    assert!(free_longest > 2.3 && start_length < 1.8, "{free_longest} {start_length}");
    let budget = 2.0;
    let mut vg = TopoVg::new(TopoVgConfig { tether_length: Some(budget), ..TopoVgConfig::default() });
    let path = vg.plan(&req, &stop, &mut rng).unwrap().path;
    assert_clear(&scene, &path, 0.05);
    let longest = tether.max_taut_length_along(&path).unwrap();
    assert!(longest <= budget, "{longest}");
    assert!(polyline_length(&path) > polyline_length(&free) + 0.1, "the detour is longer");
    let mut after = tether.clone();
    after.extend(&path).unwrap();
    assert!(after.taut_length() < 0.6, "it unwound the tether: {}", after.taut_length());
    // It is the shortest such path: the budget rules out the first class only, so the optimum
    // under it is the shortest path of the next class.
    let classes = TopoVg::default().plan_classes(&req, &stop, 2).unwrap();
    assert_eq!(polyline_length(&classes[0].path), polyline_length(&free));
    let second = polyline_length(&classes[1].path);
    assert!((polyline_length(&path) - second).abs() < 1e-9, "{} vs {second}", polyline_length(&path));
    // A budget shorter than the tether is now is a typed error.
    let mut vg = TopoVg::new(TopoVgConfig { tether_length: Some(1.0), ..TopoVgConfig::default() });
    let e = vg.plan(&req, &stop, &mut rng).unwrap_err();
    assert!(matches!(e, PlanError::TetherTooLong { limit: 1.0, .. }), "{e}");
}

/// An independent shortest path for tether-free queries, sharing nothing with the tangent graph:
/// Theta* (any-angle A*: a node's parent may be any visible ancestor) over a square lattice of
/// spacing `h`, using only the scene's exact segment test, then greedy string pulling. It returns
/// a valid collision-free path, so its length bounds the optimum from above.
fn any_angle_length(scene: &Scene, r: f64, s: Vec2, g: Vec2, h: f64) -> f64 {
    use std::collections::BinaryHeap;
    let b = scene.bounds;
    let (nx, ny) = (((b.max.x - b.min.x) / h) as usize + 1, ((b.max.y - b.min.y) / h) as usize + 1);
    // Nodes: the lattice, then the start and the goal.
    let pos = |i: usize| match i {
        i if i == nx * ny => s,
        i if i == nx * ny + 1 => g,
        i => Vec2::new(b.min.x + (i % nx) as f64 * h, b.min.y + (i / nx) as f64 * h),
    };
    let (start, goal) = (nx * ny, nx * ny + 1);
    let near = |p: Vec2| -> Vec<usize> {
        let (cx, cy) = (((p.x - b.min.x) / h).round() as i64, ((p.y - b.min.y) / h).round() as i64);
        let mut out = Vec::new();
        for dy in -2..=2 {
            for dx in -2..=2 {
                let (x, y) = (cx + dx, cy + dy);
                if x >= 0 && y >= 0 && (x as usize) < nx && (y as usize) < ny {
                    out.push(y as usize * nx + x as usize);
                }
            }
        }
        out
    };
    let goal_near = near(g);
    let mut dist = vec![f64::INFINITY; nx * ny + 2];
    let mut parent = vec![usize::MAX; nx * ny + 2];
    let mut closed = vec![false; nx * ny + 2];
    let mut open = BinaryHeap::new();
    dist[start] = 0.0;
    parent[start] = start;
    open.push(std::cmp::Reverse((g.dist(s).to_bits(), start)));
    let free = |a: Vec2, c: Vec2| scene.segment_is_free(a, c, r);
    while let Some(std::cmp::Reverse((_, u))) = open.pop() {
        if closed[u] {
            continue;
        }
        closed[u] = true;
        if u == goal {
            break;
        }
        let pu = pos(u);
        let mut nbrs = if u == start {
            near(s)
        } else {
            let (x, y) = ((u % nx) as i64, (u / nx) as i64);
            let mut v = Vec::new();
            for (dx, dy) in [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)] {
                let (a, c) = (x + dx, y + dy);
                if a >= 0 && c >= 0 && (a as usize) < nx && (c as usize) < ny {
                    v.push(c as usize * nx + a as usize);
                }
            }
            v
        };
        if goal_near.contains(&u) {
            nbrs.push(goal);
        }
        for v in nbrs {
            let pv = pos(v);
            if closed[v] || !scene.point_is_free(pv, r) || !free(pu, pv) {
                continue;
            }
            // Theta*: connect to the grandparent directly where it sees the new node.
            let gp = parent[u];
            let (via, d) =
                if free(pos(gp), pv) { (gp, dist[gp] + pos(gp).dist(pv)) } else { (u, dist[u] + pu.dist(pv)) };
            if d < dist[v] {
                dist[v] = d;
                parent[v] = via;
                open.push(std::cmp::Reverse(((d + pv.dist(g)).to_bits(), v)));
            }
        }
    }
    assert!(dist[goal].is_finite(), "the lattice search reached the goal");
    let mut path = vec![g];
    let mut i = goal;
    while i != start {
        i = parent[i];
        path.push(pos(i));
    }
    path.reverse();
    // String pulling: from each kept point, jump to the farthest point it sees.
    let mut pulled = vec![path[0]];
    let mut i = 0;
    while i + 1 < path.len() {
        let j = (i + 1..path.len()).rev().find(|&j| free(path[i], path[j])).unwrap_or(i + 1);
        pulled.push(path[j]);
        i = j;
    }
    polyline_length(&pulled)
}

#[test]
fn on_tether_free_queries_it_matches_an_independent_any_angle_search_within_one_percent() {
    // A lattice path needs lattice points with clearance r, so it cannot use a gap only just wider
    // than 2r that the exact optimum slips through: the check is a sandwich, the optimum at r below
    // the lattice length at r, and that within 1 % of the optimum at r + h (paths with clearance
    // r + h, which the lattice can follow). Ten benchmark queries on seeds no other test uses.
    let base = base_map("dense2d").unwrap();
    let (r, h) = (0.05, 0.005);
    let mut checked = 0;
    for seed in 100..200u64 {
        let scene = random_scene(&base, &SceneGenConfig::default(), seed);
        let trial = sample_trial(&scene, &TrialConfig::default(), seed).unwrap();
        let (s, g) = (trial.anchor, trial.waypoints[0]);
        let Ok(wide) = plan(&scene, r + h, s, g, None) else { continue };
        let vg = polyline_length(&plan(&scene, r, s, g, None).unwrap());
        let wide = polyline_length(&wide);
        let grid = any_angle_length(&scene, r, s, g, h);
        // Optimal: never longer than another valid path (the drawn arcs' polygons add ≤ 3e-4).
        assert!(vg <= grid * (1.0 + 3e-4), "seed {seed}: topo-vg {vg} > any-angle {grid}");
        assert!(grid <= wide * 1.01, "seed {seed}: any-angle {grid} more than 1 % over topo-vg at r + h {wide}");
        checked += 1;
        if checked == 10 {
            break;
        }
    }
    assert_eq!(checked, 10);
}
