//! The expert pipeline on the dense2d map.
#![allow(clippy::unwrap_used)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tmpd_expert::{ExpertConfig, expert_trajectory};
use tmpd_geom::{Vec2, base_map};

#[test]
fn expert_trajectories_are_smooth_and_collision_free() {
    let scene = base_map("dense2d").unwrap();
    // MPD's clearance: at the default 0.05 dense2d splits into pockets and these pairs are drawn
    // without the dataset's same-pocket filter.
    let cfg = ExpertConfig { robot_radius: 0.03, ..ExpertConfig::default() };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut ok, mut tried) = (0, 0);
    while tried < 40 {
        let s = Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let g = Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        if !(scene.point_is_free(s, cfg.robot_radius) && scene.point_is_free(g, cfg.robot_radius) && s.dist(g) > 1.0) {
            continue;
        }
        tried += 1;
        if let Ok(t) = expert_trajectory(&scene, s, g, &cfg, &mut rng) {
            ok += 1;
            assert_eq!(t.len(), 64);
            assert!(t[0].dist(s) < 1e-3 && t[63].dist(g) < 1e-3, "{:?} {:?}", t[0], t[63]);
            assert!(t.windows(2).all(|w| scene.segment_is_free(w[0], w[1], cfg.robot_radius)));
            // Bounds the current pipeline meets with a margin of about 2 (its worst over these
            // pairs: 0.56 rad and 2400); an RRT polyline resampled to 64 points turns by up to π
            // at its vertices.
            let turn = t.windows(3).map(|w| turning_angle(w[1] - w[0], w[2] - w[1])).fold(0.0, f64::max);
            assert!(turn < 1.0, "turns by {turn} rad between two waypoints");
            let smoothness = tmpd_geom::smoothness(&t);
            assert!(smoothness < 5000.0, "smoothness {smoothness}");
        }
    }
    assert!(ok * 10 >= tried * 6, "{ok}/{tried}");
}

/// The angle between two directions, in `[0, π]`.
fn turning_angle(a: Vec2, b: Vec2) -> f64 {
    (a.x * b.y - a.y * b.x).atan2(a.x * b.x + a.y * b.y).abs()
}
