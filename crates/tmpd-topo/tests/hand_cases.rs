//! Hand-made tether cases with known answers.

use std::f64::consts::{PI, TAU};
use std::sync::Arc;
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2, polyline_length};
use tmpd_topo::{FreeSpace, TetherState, max_abs, winding_vector};

fn one_circle() -> Scene {
    Scene {
        bounds: Bounds { min: Vec2::new(-1.0, -1.0), max: Vec2::new(1.0, 1.0) },
        obstacles: vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)],
        name: None,
        source: None,
    }
}

fn arc(r: f64, from: f64, to: f64, n: usize) -> Vec<Vec2> {
    (0..=n).map(|i| from + (to - from) * i as f64 / n as f64).map(|t| Vec2::new(t.cos(), t.sin()) * r).collect()
}

#[test]
fn loop_of_1_2_turns_is_tangled_and_unwinding_untangles() {
    let space = Arc::new(FreeSpace::new(&one_circle()).unwrap());
    let mut path = arc(0.5, 0.0, 1.2 * TAU, 400);
    let mut t = TetherState::from_path(space.clone(), &path).unwrap();
    assert!((t.winding()[0] - 1.2).abs() < 1e-9);
    assert!(t.is_tangled(0.95));
    let taut = t.taut();
    assert!((max_abs(&winding_vector(&taut, space.centers())) - 1.2).abs() < 1e-9);
    // The taut tether hugs the circle: two tangents of length sqrt(0.5² − 0.2²) plus the wrapped arc.
    let tangent = (0.25f64 - 0.04).sqrt();
    let beta = (0.2f64 / 0.5).acos();
    let wrap = 1.2 * TAU - 2.0 * beta;
    let expected = 2.0 * tangent + 0.2 * wrap;
    assert!((polyline_length(&taut) - expected).abs() < 2e-3, "{} vs {expected}", polyline_length(&taut));
    // Unwind the same loop again.
    let back: Vec<Vec2> = arc(0.5, 1.2 * TAU, 0.0, 400);
    t.extend(&back).unwrap();
    assert!(t.max_abs_winding() < 1e-9);
    assert!(!t.is_tangled(0.95));
    let taut = t.taut();
    assert_eq!(taut.len(), 2, "{taut:?}");
    path.extend(back);
    assert_eq!(t.homotopy_key(), space.homotopy_key(&path).unwrap());
}

#[test]
fn half_turn_goes_around_one_side() {
    let space = Arc::new(FreeSpace::new(&one_circle()).unwrap());
    let path = arc(0.5, 0.0, PI, 50);
    let taut = TetherState::from_path(space, &path).unwrap().taut();
    let tangent = (0.25f64 - 0.04).sqrt();
    let beta = (0.2f64 / 0.5).acos();
    let expected = 2.0 * tangent + 0.2 * (PI - 2.0 * beta);
    assert!((polyline_length(&taut) - expected).abs() < 1e-4, "{}", polyline_length(&taut));
    assert_eq!(taut[0], path[0]);
    assert_eq!(*taut.last().unwrap(), *path.last().unwrap());
}
