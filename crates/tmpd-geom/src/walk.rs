//! Seeded collision-free random walks: test inputs for the tether model, and the demo's motion.

use crate::{Scene, Vec2};
use rand::{Rng, RngExt};

/// A random walk of up to `steps` segments of length `step` from `start`, turning smoothly; every
/// segment keeps at least `clearance` from obstacles and bounds (exact tests), and a blocked step
/// turns the heading away. Stops early after `50 · steps` blocked tries.
pub fn random_walk(
    scene: &Scene,
    rng: &mut impl Rng,
    start: Vec2,
    steps: usize,
    step: f64,
    clearance: f64,
) -> Vec<Vec2> {
    let mut pts = vec![start];
    let mut heading: f64 = rng.random_range(0.0..std::f64::consts::TAU);
    let mut p = start;
    let mut tries = 0;
    while pts.len() <= steps && tries < 50 * steps {
        tries += 1;
        heading += rng.random_range(-0.8..0.8);
        let q = p + Vec2::new(heading.cos(), heading.sin()) * step;
        if scene.segment_is_free(p, q, clearance) {
            pts.push(q);
            p = q;
        } else {
            heading += rng.random_range(1.0..3.0);
        }
    }
    pts
}
