//! Topo-VG, the optimal tangle-free planner, against closed forms and the other planners.
#![allow(clippy::unwrap_used, missing_docs)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::sync::Arc;
use tmpd_geom::{
    Bounds, Obstacle, Scene, SceneGenConfig, TrialConfig, Vec2, base_map, polyline_length, random_scene, sample_trial,
};
use tmpd_plan::{PlanError, PlanRequest, Planner, StopCondition, TopoAstar, TopoAstarConfig, TopoVg};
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
