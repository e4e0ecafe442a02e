//! TMPD's unwinding retries: the prefixes that retrace a hand-made history.
#![allow(clippy::unwrap_used, missing_docs)]

use std::f64::consts::PI;
use std::sync::Arc;
use tmpd_diffusion::retrace_prefixes;
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2, polyline_length};
use tmpd_topo::{FreeSpace, TetherState};

fn arc(r: f64, a0: f64, a1: f64) -> Vec<Vec2> {
    let n = (((a1 - a0).abs() / 0.05).ceil() as usize).max(2);
    (0..=n).map(|k| a0 + (a1 - a0) * k as f64 / n as f64).map(|a| Vec2::new(r * a.cos(), r * a.sin())).collect()
}

#[test]
fn the_prefixes_retrace_the_history_and_the_longest_unwinds_it() {
    let scene = Scene {
        bounds: Bounds { min: Vec2::new(-1.0, -1.0), max: Vec2::new(1.0, 1.0) },
        obstacles: vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.2)],
        name: None,
        source: None,
    };
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    // ¾ turn counter-clockwise around the obstacle (length 1.88 < the 2 m retraced).
    let history = arc(0.4, PI, 2.5 * PI);
    let tether = TetherState::from_path(space, &history).unwrap();
    let total = polyline_length(&history);
    let prefixes = retrace_prefixes(&tether, &scene, 0.05);
    assert_eq!(prefixes.len(), 8);
    for (k, p) in prefixes.iter().enumerate() {
        assert_eq!(p[0], *history.last().unwrap(), "each starts at the robot");
        let back: Vec<Vec2> = history.iter().rev().take(p.len()).copied().collect();
        assert_eq!(*p, back, "and walks the history back");
        let want = (k + 1) as f64 * total / 8.0;
        let len = polyline_length(p);
        assert!(len >= want - 1e-9 && len < want + 0.021, "prefix {k}: {len} vs {want}");
    }
    // Retracing all of it winds the tether back to nothing; half of it, by half.
    let mut back = tether.clone();
    back.extend(&prefixes[7][1..]).unwrap();
    assert!(back.max_abs_winding() < 0.01, "{}", back.max_abs_winding());
    let mut half = tether.clone();
    half.extend(&prefixes[3][1..]).unwrap();
    assert!((half.max_abs_winding() - 0.375).abs() < 0.02, "{}", half.max_abs_winding());
    // History points the robot cannot stand on (here: an obstacle grown over them) end no prefix.
    let blocked = Scene { obstacles: vec![Obstacle::circle(Vec2::new(0.0, 0.0), 0.37)], ..scene.clone() };
    assert!(retrace_prefixes(&tether, &blocked, 0.05).is_empty());
}
