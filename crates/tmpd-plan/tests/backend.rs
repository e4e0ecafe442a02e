//! The topological back-end (Algorithm 1) on a hand-made history.
#![allow(clippy::unwrap_used, missing_docs)]

use std::f64::consts::PI;
use std::sync::Arc;
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2};
use tmpd_plan::{BackendConfig, backend};
use tmpd_topo::{ClassKey, FreeSpace, TetherState};

fn scene() -> Scene {
    Scene::new(Bounds::square(1.0), vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)])
}

/// An arc of radius `r` around the origin from angle `a0` to `a1` (radians).
fn arc(r: f64, a0: f64, a1: f64) -> Vec<Vec2> {
    let n = (((a1 - a0).abs() / 0.05).ceil() as usize).max(2);
    (0..=n)
        .map(|k| {
            let a = a0 + (a1 - a0) * k as f64 / n as f64;
            Vec2::new(r * a.cos(), r * a.sin())
        })
        .collect()
}

/// The tether went ¾ turn counter-clockwise around the obstacle, from angle π to the top
/// (angle π/2); the goal is on the right (angle 0). Going on clockwise (¼ turn back) leaves ½
/// turn; going on counter-clockwise (¾ turn more) makes 1½ turns: tangled.
fn setup() -> (TetherState, Vec<Vec2>, Vec<Vec2>) {
    let space = Arc::new(FreeSpace::new(&scene()).unwrap());
    let history = arc(0.4, PI, 2.5 * PI);
    let tether = TetherState::from_path(space, &history).unwrap();
    let here = *history.last().unwrap();
    let ccw = arc(0.4, 2.5 * PI, 4.0 * PI);
    let cw = arc(0.4, 2.5 * PI, 2.0 * PI);
    assert!(ccw[0].dist(here) < 1e-12 && cw[0].dist(here) < 1e-12);
    assert!(ccw.last().unwrap().dist(*cw.last().unwrap()) < 1e-9, "both end at the goal");
    (tether, ccw, cw)
}

#[test]
fn the_best_scored_candidate_tangles_and_the_back_end_picks_the_other_class() {
    let (tether, ccw, cw) = setup();
    assert!((tether.max_abs_winding() - 0.75).abs() < 1e-6);
    // Length dominates the score and the tangling class is made the shorter one by a detour in
    // the other: the back-end must evaluate it first, veto it, and take the second.
    // The clockwise class by a wide detour: out to radius 0.9, a quarter turn there, back in.
    let mut detour = vec![cw[0]];
    detour.extend(arc(0.9, 0.5 * PI, 0.0));
    detour.push(*cw.last().unwrap());
    assert!(tmpd_geom::polyline_length(&detour) > tmpd_geom::polyline_length(&ccw));
    let cfg = BackendConfig { length_weight: 100.0, ..BackendConfig::default() };
    let candidates = vec![ccw.clone(), detour.clone(), ccw.clone()];
    let sel = backend::select(&tether, &candidates, &cfg).unwrap().unwrap();
    assert_eq!(sel.classes.len(), 2, "the two copies of the counter-clockwise path are one class");
    assert_eq!(sel.classes[0].members, 2);
    assert_eq!(sel.classes[0].candidate, 0, "the tangling class ranks first");
    assert_eq!(sel.candidate, 1, "and is vetoed");
    assert_eq!(sel.evaluated, 2);
    assert!(sel.tangle_free);
    assert!((sel.max_abs_winding - 0.5).abs() < 1e-3, "{}", sel.max_abs_winding);
}

#[test]
fn with_the_paper_energy_the_untangling_class_ranks_first() {
    let (tether, ccw, cw) = setup();
    let sel = backend::select(&tether, &[ccw, cw], &BackendConfig::default()).unwrap().unwrap();
    assert_eq!(sel.candidate, 1);
    assert_eq!(sel.evaluated, 1, "lazy: one taut tether computed");
    assert!(sel.classes[0].topo_energy < sel.classes[1].topo_energy);
}

#[test]
fn when_every_class_tangles_the_best_scored_one_is_returned() {
    let (tether, ccw, _) = setup();
    let sel = backend::select(&tether, &[ccw], &BackendConfig::default()).unwrap().unwrap();
    assert_eq!(sel.candidate, 0);
    assert!(!sel.tangle_free);
    assert!(sel.max_abs_winding >= 0.95);
    assert!(backend::select(&tether, &[], &BackendConfig::default()).unwrap().is_none());
}

#[test]
fn the_winding_grouping_merges_paths_with_close_winding_vectors() {
    let (tether, ccw, cw) = setup();
    let cfg = BackendConfig { class_key: ClassKey::Winding { tolerance: 0.3 }, ..BackendConfig::default() };
    let sel = backend::select(&tether, &[cw.clone(), ccw, cw], &cfg).unwrap().unwrap();
    assert_eq!(sel.classes.len(), 2);
    assert_eq!(sel.classes.iter().map(|c| c.members).sum::<usize>(), 3);
}

#[test]
fn an_empty_candidate_is_an_error_not_a_panic() {
    // Regression (issue 15): the back-end sliced `[1..]` off every candidate.
    let (tether, ccw, _) = setup();
    let err = backend::select(&tether, &[ccw, Vec::new()], &BackendConfig::default()).unwrap_err();
    assert!(matches!(err, tmpd_plan::PlanError::EmptyCandidate { index: 1 }), "{err}");
    assert!(backend::select(&tether, &[], &BackendConfig::default()).unwrap().is_none(), "no candidates: none");
}

/// Three posts in a row; from the left to the right of them a path that weaves (over, under,
/// over) is short but wraps them by a large total angle, one that goes over all three wraps
/// little. Neither winds anything past ¾ turn.
fn posts() -> (TetherState, Vec<Vec2>, Vec<Vec2>) {
    let obstacles = [-0.4, 0.0, 0.4].map(|x| Obstacle::circle(Vec2::new(x, 0.0), 0.1)).to_vec();
    let space = Arc::new(FreeSpace::new(&Scene::new(Bounds::square(1.0), obstacles)).unwrap());
    let tether = TetherState::new(space, Vec2::new(-0.8, 0.0)).unwrap();
    let p = |x: f64, y: f64| Vec2::new(x, y);
    let weave = vec![p(-0.8, 0.0), p(-0.4, 0.16), p(-0.2, 0.0), p(0.0, -0.16), p(0.2, 0.0), p(0.4, 0.16), p(0.8, 0.0)];
    let over = vec![p(-0.8, 0.0), p(-0.6, 0.3), p(0.6, 0.3), p(0.8, 0.0)];
    (tether, weave, over)
}

#[test]
fn the_capstan_veto_refuses_a_tether_that_holds_too_hard() {
    let (tether, weave, over) = posts();
    let ratio = |path: &[Vec2]| {
        let mut t = tether.clone();
        t.extend(&path[1..]).unwrap();
        assert!(t.max_abs_winding() < 0.95, "tangle-free by winding");
        t.capstan_ratio(0.3)
    };
    let (hard, soft) = (ratio(&weave), ratio(&over));
    assert!(hard > soft * 1.2, "the weave holds harder: {hard} vs {soft}");
    let winding_only = BackendConfig::default();
    let capstan = BackendConfig {
        capstan: Some(tmpd_plan::CapstanVeto { mu: 0.3, max_ratio: 0.5 * (hard + soft) }),
        ..BackendConfig::default()
    };
    // Alone, the weave passes the winding veto but not the capstan veto (the fallback).
    let alone = [weave.clone()];
    assert!(backend::select(&tether, &alone, &winding_only).unwrap().unwrap().tangle_free);
    let refused = backend::select(&tether, &alone, &capstan).unwrap().unwrap();
    assert!(!refused.tangle_free && refused.candidate == 0);
    // With both, the capstan veto takes the path over the top.
    let both = [weave, over];
    let chosen = backend::select(&tether, &both, &capstan).unwrap().unwrap();
    assert!(chosen.tangle_free && chosen.candidate == 1, "{chosen:?}");
    // Bad settings are typed errors naming the field.
    let bad = BackendConfig { capstan: Some(tmpd_plan::CapstanVeto { mu: 0.3, max_ratio: 1.0 }), ..capstan };
    match backend::select(&tether, &both, &bad) {
        Err(tmpd_plan::PlanError::InvalidSetting { field, .. }) => assert_eq!(field, "backend.capstan.max_ratio"),
        other => panic!("{other:?}"),
    }
}
