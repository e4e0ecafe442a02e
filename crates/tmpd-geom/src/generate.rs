//! The paper's random benchmark scenes (Sec. V-A; reference README, "Random benchmark scenes").

use crate::{Obstacle, Scene, Shape, Vec2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Parameters of the random benchmark scene generator; the defaults are the paper's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneGenConfig {
    /// At most this fraction of the base map's circles is removed; the number removed is uniform
    /// in `0..=floor(fraction · n)` (the paper: "a subset of the obstacles is randomly removed").
    pub max_removed_fraction: f64,
    /// Number of circles to add.
    pub extra_circles: usize,
    /// Radius range of added circles.
    pub circle_radius: [f64; 2],
    /// Number of boxes to add.
    pub extra_boxes: usize,
    /// Range of each side length of added boxes (sampled independently per side).
    pub box_side: [f64; 2],
    /// Added centres are sampled uniformly in `[-placement, placement]²`.
    pub placement: f64,
    /// Minimum distance from an added centre to every other obstacle centre.
    pub min_center_spacing: f64,
    /// Rejection-sampling tries per added obstacle; one that finds no place is skipped.
    pub tries: usize,
}

impl Default for SceneGenConfig {
    fn default() -> Self {
        Self {
            max_removed_fraction: 0.5,
            extra_circles: 12,
            circle_radius: [0.08, 0.11],
            extra_boxes: 12,
            box_side: [0.15, 0.18],
            placement: 0.9,
            min_center_spacing: 0.3,
            tries: 50,
        }
    }
}

/// A random benchmark scene: the base map's circles (boxes dropped), a random subset of them
/// removed, then added circles and boxes placed by rejection sampling. Base obstacles carry
/// `fixed = true`, added ones `fixed = false`. Deterministic for a seed.
pub fn random_scene(base: &Scene, cfg: &SceneGenConfig, seed: u64) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut obstacles: Vec<Obstacle> =
        base.obstacles.iter().filter(|o| matches!(o.shape, Shape::Circle { .. })).map(|o| o.with_fixed(true)).collect();
    let n_remove = rng.random_range(0..=(cfg.max_removed_fraction * obstacles.len() as f64).floor() as usize);
    for _ in 0..n_remove {
        let i = rng.random_range(0..obstacles.len());
        obstacles.remove(i);
    }
    let kinds = std::iter::repeat_n(true, cfg.extra_circles).chain(std::iter::repeat_n(false, cfg.extra_boxes));
    for is_circle in kinds {
        for _ in 0..cfg.tries {
            let c = Vec2::new(
                rng.random_range(-cfg.placement..=cfg.placement),
                rng.random_range(-cfg.placement..=cfg.placement),
            );
            let shape = if is_circle {
                Shape::Circle { center: c, radius: rng.random_range(cfg.circle_radius[0]..=cfg.circle_radius[1]) }
            } else {
                let h = Vec2::new(
                    rng.random_range(cfg.box_side[0]..=cfg.box_side[1]),
                    rng.random_range(cfg.box_side[0]..=cfg.box_side[1]),
                );
                Shape::Box { center: c, half_extents: h * 0.5 }
            };
            if obstacles.iter().all(|o| o.shape.center().dist(c) >= cfg.min_center_spacing) {
                obstacles.push(Obstacle { shape, fixed: Some(false) });
                break;
            }
        }
    }
    Scene {
        bounds: base.bounds,
        obstacles,
        name: Some(format!("{}-random-{seed}", base.name.as_deref().unwrap_or("scene"))),
        source: None,
    }
}
