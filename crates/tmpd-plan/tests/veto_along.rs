//! The veto at every instant (issue 16, `VetoMode::Along`): a step that winds an obstacle past the
//! threshold and back passes the paper's end check and must fail the along check.
#![allow(clippy::unwrap_used, missing_docs)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;
use std::sync::Arc;
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2, polyline_length};
use tmpd_plan::{BackendConfig, PlanRequest, Planner, StopCondition, TopoAstar, TopoAstarConfig, backend};
use tmpd_topo::{FreeSpace, TetherState, Veto, VetoMode, max_abs_winding_along};

/// Points every ≤ 0.05 rad on the circle of radius `r` about the origin, from `t0` to `t1` turns.
fn arc(r: f64, t0: f64, t1: f64) -> Vec<Vec2> {
    let n = (((t1 - t0).abs() * TAU / 0.05).ceil() as usize).max(2);
    (0..=n)
        .map(|k| {
            let a = TAU * (t0 + (t1 - t0) * k as f64 / n as f64);
            Vec2::new(r * a.cos(), r * a.sin())
        })
        .collect()
}

fn joined(parts: &[Vec<Vec2>]) -> Vec<Vec2> {
    let mut out = parts[0].clone();
    for p in &parts[1..] {
        out.extend_from_slice(&p[1..]);
    }
    out
}

#[test]
fn the_back_end_takes_a_step_that_winds_past_the_threshold_and_back_only_under_end() {
    let scene = Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)]);
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    // The tether went 0.8 turn counter-clockwise about the obstacle.
    let tether = TetherState::from_path(space, &arc(0.6, 0.0, 0.8)).unwrap();
    // Short: on to 0.97 turn and back to 0.83. Long: back clockwise to −0.17.
    let overshoot = joined(&[arc(0.6, 0.8, 0.97), arc(0.6, 0.97, 0.83)]);
    let back = arc(0.6, 0.8, -0.17);
    assert!(overshoot.last().unwrap().dist(*back.last().unwrap()) < 1e-9, "both end at the goal");
    // Length dominates the score, so the overshooting class ranks first.
    let end = BackendConfig { length_weight: 100.0, ..BackendConfig::default() };
    let along = BackendConfig { veto: VetoMode::Along, ..end };
    let candidates = [overshoot, back];
    let sel = backend::select(&tether, &candidates, &end).unwrap().unwrap();
    assert_eq!((sel.classes[0].candidate, sel.candidate), (0, 0), "end: the overshoot passes");
    assert!(sel.tangle_free && (sel.max_abs_winding - 0.83).abs() < 1e-3, "{}", sel.max_abs_winding);
    let sel = backend::select(&tether, &candidates, &along).unwrap().unwrap();
    assert_eq!((sel.candidate, sel.evaluated), (1, 2), "along: the overshoot is vetoed, the other class taken");
    assert!(sel.tangle_free && (sel.max_abs_winding - 0.17).abs() < 1e-3, "{}", sel.max_abs_winding);
    // With only the overshoot, along falls back to it (the paper's fallback) and says it tangles.
    let sel = backend::select(&tether, &candidates[..1], &along).unwrap().unwrap();
    assert_eq!(sel.candidate, 0);
    assert!(!sel.tangle_free);
}

/// A unit obstacle at the origin and, in the lower right, a pocket open only at its right end,
/// whose top-right corner lies at about −9° about the origin.
fn pocket_scene() -> Scene {
    let wall = |cx: f64, cy: f64, hx: f64, hy: f64| Obstacle::rect(Vec2::new(cx, cy), Vec2::new(hx, hy));
    Scene::new(
        Bounds::square(1.0),
        vec![
            Obstacle::circle(Vec2::new(0.0, 0.0), 0.2),
            wall(0.3, -0.575, 0.02, 0.425),  // left, down to the bounds
            wall(0.55, -0.15, 0.25, 0.02),   // top
            wall(0.65, -0.865, 0.35, 0.135), // bottom, out to the bounds
        ],
    )
}

#[test]
fn topo_astar_goes_the_long_way_round_when_the_short_way_winds_past_the_threshold_mid_step() {
    let scene = pocket_scene();
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    // The tether went ¾ turn counter-clockwise about the round obstacle, to below it.
    let history = arc(0.6, 0.0, 0.75);
    let tether = TetherState::from_path(space, &history).unwrap();
    let (start, goal) = (*history.last().unwrap(), Vec2::new(0.5, -0.45));
    let centers: Vec<Vec2> = scene.obstacles.iter().map(|o| o.shape.center()).collect();
    let veto = Veto::default();
    // The short way: over the pocket's top wall, round its corner, back in. It ends tangle-free
    // (0.88 turn) but winds 0.98 turn on the way: the paper's end check would take it.
    let short = vec![start, Vec2::new(0.25, -0.09), Vec2::new(0.9, -0.09), Vec2::new(0.9, -0.45), goal];
    assert!(scene.check_path(&short, 0.02, 1e-9).is_ok());
    let mut after = tether.clone();
    after.extend(&short[1..]).unwrap();
    assert!(veto.allows(after.winding()), "{:?}", after.winding());
    assert!(!veto.allows_along(tether.winding(), &short, &centers));
    let req = PlanRequest { scene: &scene, robot_radius: 0.02, start, goal, tether: Some(&tether) };
    let mut paths = Vec::new();
    for veto_mode in [VetoMode::End, VetoMode::Along] {
        let mut planner = TopoAstar::new(TopoAstarConfig { veto: veto_mode, ..TopoAstarConfig::default() });
        let out = planner.plan(&req, &StopCondition::time(60.0), &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
        // Topo-A* checks every state it makes, so it never takes the short way, in either mode.
        let w = max_abs_winding_along(tether.winding(), &out.path, &centers);
        assert!(w < 0.95, "{veto_mode:?}: {w}");
        assert!(polyline_length(&out.path) > polyline_length(&short) + 0.5, "{veto_mode:?}: the long way");
        paths.push(out.path);
    }
    assert_eq!(paths[0], paths[1], "per-state pruning is the along check: both modes give the same path");
}
