//! Shared generators for tests and benchmarks: random benchmark scenes and collision-free
//! wandering, wrapping and retracing paths.
#![allow(dead_code, missing_docs)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;
use tmpd_geom::{Scene, SceneGenConfig, Shape, Vec2, base_map, random_scene};

pub const CLEARANCE: f64 = 1e-3;

pub fn scene(seed: u64) -> Scene {
    random_scene(&base_map("dense2d").expect("embedded map"), &SceneGenConfig::default(), seed)
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub fn free_point(scene: &Scene, rng: &mut ChaCha8Rng) -> Vec2 {
    loop {
        let p = Vec2::new(rng.random_range(-0.95..0.95), rng.random_range(-0.95..0.95));
        if scene.point_is_free(p, 0.02) {
            return p;
        }
    }
}

/// A random walk of `n` steps from `start`, every segment with clearance ≥ `CLEARANCE`.
pub fn wander(scene: &Scene, rng: &mut ChaCha8Rng, start: Vec2, n: usize, step: f64) -> Vec<Vec2> {
    tmpd_geom::random_walk(scene, rng, start, n, step, CLEARANCE)
}

/// Loops around obstacle `i` on a circle just outside it, `turns` times (negative: clockwise),
/// starting at angle `phase`; `None` if that orbit is not collision-free.
pub fn orbit(scene: &Scene, i: usize, turns: f64, phase: f64, margin: f64) -> Option<Vec<Vec2>> {
    let o = scene.obstacles[i].shape;
    let r = match o {
        Shape::Circle { radius, .. } => radius,
        Shape::Box { half_extents, .. } => half_extents.norm(),
    } + margin;
    let n = ((turns.abs() * 120.0).ceil() as usize).max(8);
    let pts: Vec<Vec2> = (0..=n)
        .map(|k| {
            let t = phase + TAU * turns * k as f64 / n as f64;
            o.center() + Vec2::new(t.cos(), t.sin()) * r
        })
        .collect();
    pts.windows(2).all(|w| scene.segment_is_free(w[0], w[1], CLEARANCE)).then_some(pts)
}

/// A wandering lead-in, a multi-turn wrap (possibly back and forth) of a reachable obstacle, and
/// a wandering tail; `None` when no obstacle near the walk can be orbited.
pub fn wrapping_path(scene: &Scene, rng: &mut ChaCha8Rng) -> Option<Vec<Vec2>> {
    let start = free_point(scene, rng);
    for _ in 0..40 {
        let i = rng.random_range(0..scene.obstacles.len());
        let turns = rng.random_range(1.2..3.5) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let phase = rng.random_range(0.0..TAU);
        let margin = rng.random_range(0.005..0.05);
        let Some(mut wrap) = orbit(scene, i, turns, phase, margin) else { continue };
        if !scene.segment_is_free(start, wrap[0], CLEARANCE) {
            continue;
        }
        if rng.random_bool(0.4) {
            // Go back part of the way.
            let k = rng.random_range(1..wrap.len());
            let back: Vec<Vec2> = wrap[wrap.len() - k..wrap.len() - 1].iter().rev().copied().collect();
            wrap.extend(back);
        }
        let mut path = vec![start];
        path.extend(wrap);
        let end = *path.last()?;
        path.extend(wander(scene, rng, end, 30, 0.04).into_iter().skip(1));
        return Some(path);
    }
    None
}

/// The path followed by a reversed prefix of itself (it retraces its own steps).
pub fn retrace(path: &[Vec2], keep: usize) -> Vec<Vec2> {
    let mut p = path.to_vec();
    let k = keep.min(path.len() - 1);
    p.extend(path[path.len() - 1 - k..path.len() - 1].iter().rev());
    p
}

/// One test path of kind `k % 3`: wandering, wrapping, or wandering-and-retracing.
pub fn test_path(scene: &Scene, seed: u64) -> Vec<Vec2> {
    let mut r = rng(seed);
    match seed % 3 {
        1 => {
            if let Some(p) = wrapping_path(scene, &mut r) {
                return p;
            }
            let s = free_point(scene, &mut r);
            wander(scene, &mut r, s, 200, 0.04)
        }
        2 => {
            let s = free_point(scene, &mut r);
            let w = wander(scene, &mut r, s, 150, 0.05);
            let keep = r.random_range(1..w.len().max(2));
            retrace(&w, keep)
        }
        _ => {
            let s = free_point(scene, &mut r);
            wander(scene, &mut r, s, 300, 0.04)
        }
    }
}
