//! Lifelong trials: an anchor and a sequence of waypoints on a scene (paper Sec. IV).

use crate::error::field_err;
use crate::{Components, GeomError, Lattice, Scene, Vec2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Parameters of lifelong trial sampling.
///
/// The spacing rules are ours (the paper does not give them): consecutive goals are more than
/// `min_step` apart, as MPD's start/goal pairs (‖start − goal‖ > 1.0), so every step is a real
/// traversal of the map, and no two points of the trial are closer than `min_separation`. Every
/// waypoint is also reachable from the anchor by the robot: the random scenes leave pockets that
/// a robot of radius 0.05 cannot enter, and a trial through one would test nothing. So all points lie
/// in the largest connected region of the robot's free space.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialConfig {
    /// Number of waypoints after the anchor.
    pub waypoints: usize,
    /// Robot radius: every point has at least this clearance from obstacles and bounds.
    pub robot_radius: f64,
    /// Minimum distance between consecutive points (anchor → g1 → … → gN).
    pub min_step: f64,
    /// Minimum distance between any two points of the trial.
    pub min_separation: f64,
    /// Rejection-sampling tries per point.
    pub tries: usize,
    /// Lattice spacing of the reachability check (points joined by collision-free moves).
    pub reach_resolution: f64,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            waypoints: 5,
            robot_radius: 0.05,
            min_step: 1.0,
            min_separation: 0.3,
            tries: 100_000,
            reach_resolution: 0.01,
        }
    }
}

/// An anchor `g0` and waypoints `g1..gN`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// Where the tether is fixed; the robot starts here.
    pub anchor: Vec2,
    /// The goals, visited in order.
    pub waypoints: Vec<Vec2>,
}

/// Samples a trial with a seeded RNG (deterministic for a seed). A robot radius that leaves no
/// free space is a [`GeomError::NoFreeSpace`], a lattice spacing that gives no usable lattice a
/// [`GeomError::Field`] naming the setting; a point that rejection sampling cannot place is a [`GeomError::NoSample`].
pub fn sample_trial(scene: &Scene, cfg: &TrialConfig, seed: u64) -> Result<Trial, GeomError> {
    let lattice = Lattice::corners(&scene.bounds, cfg.reach_resolution).ok_or_else(|| {
        field_err(
            "reach_resolution",
            format!("must be a positive spacing giving at most {} lattice points", Lattice::MAX_POINTS),
        )
    })?;
    let reach = Components::new(scene, cfg.robot_radius, lattice);
    let Some(component) = reach.largest() else {
        return Err(GeomError::NoFreeSpace { robot_radius: cfg.robot_radius });
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (lo, hi) = (scene.bounds.min, scene.bounds.max);
    let mut points: Vec<Vec2> = Vec::with_capacity(cfg.waypoints + 1);
    while points.len() <= cfg.waypoints {
        let mut found = None;
        for _ in 0..cfg.tries {
            let p = Vec2::new(rng.random_range(lo.x..=hi.x), rng.random_range(lo.y..=hi.y));
            let far_from_last = points.last().is_none_or(|q| q.dist(p) > cfg.min_step);
            if far_from_last
                && points.iter().all(|q| q.dist(p) >= cfg.min_separation)
                && scene.point_is_free(p, cfg.robot_radius)
                && reach.component(scene, p) == Some(component)
            {
                found = Some(p);
                break;
            }
        }
        let what = if points.is_empty() { "trial anchor" } else { "trial waypoint" };
        points.push(found.ok_or(GeomError::NoSample { what, tries: cfg.tries })?);
    }
    Ok(Trial { anchor: points[0], waypoints: points[1..].to_vec() })
}
