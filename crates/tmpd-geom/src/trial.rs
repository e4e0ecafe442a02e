//! Lifelong trials: an anchor and a sequence of waypoints on a scene (paper Sec. IV).

use crate::{GeomError, Scene, Vec2};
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

/// Samples a trial with a seeded RNG (deterministic for a seed).
pub fn sample_trial(scene: &Scene, cfg: &TrialConfig, seed: u64) -> Result<Trial, GeomError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (lo, hi) = (scene.bounds.min, scene.bounds.max);
    let reach = Reach::new(scene, cfg.robot_radius, cfg.reach_resolution);
    let component = reach.largest();
    let mut points: Vec<Vec2> = Vec::with_capacity(cfg.waypoints + 1);
    while points.len() <= cfg.waypoints {
        let mut found = None;
        for _ in 0..cfg.tries {
            let p = Vec2::new(rng.random_range(lo.x..=hi.x), rng.random_range(lo.y..=hi.y));
            let far_from_last = points.last().is_none_or(|q| q.dist(p) > cfg.min_step);
            if far_from_last
                && points.iter().all(|q| q.dist(p) >= cfg.min_separation)
                && scene.point_is_free(p, cfg.robot_radius)
                && component.is_some()
                && reach.component(scene, p) == component
            {
                found = Some(p);
                break;
            }
        }
        points.push(found.ok_or(GeomError::NoSample { what: "trial waypoint", tries: cfg.tries })?);
    }
    Ok(Trial { anchor: points[0], waypoints: points[1..].to_vec() })
}

/// Connected components of the robot's free space, approximated from inside: lattice points
/// joined by collision-free straight moves (exact segment tests) to their 4 neighbours.
struct Reach {
    lo: Vec2,
    res: f64,
    nx: usize,
    ny: usize,
    radius: f64,
    label: Vec<u32>,
}

impl Reach {
    const NONE: u32 = u32::MAX;

    fn new(scene: &Scene, radius: f64, res: f64) -> Self {
        let lo = scene.bounds.min;
        let size = scene.bounds.size();
        let (nx, ny) = ((size.x / res) as usize + 1, (size.y / res) as usize + 1);
        let at = |i: usize, j: usize| lo + Vec2::new(i as f64 * res, j as f64 * res);
        let free: Vec<bool> = (0..nx * ny).map(|k| scene.point_is_free(at(k % nx, k / nx), radius)).collect();
        let mut label = vec![Self::NONE; nx * ny];
        let mut stack = Vec::new();
        for seed in 0..nx * ny {
            if !free[seed] || label[seed] != Self::NONE {
                continue;
            }
            label[seed] = seed as u32;
            stack.push(seed);
            while let Some(k) = stack.pop() {
                let (i, j) = (k % nx, k / nx);
                let nbrs = [
                    (i + 1 < nx).then(|| k + 1),
                    (i > 0).then(|| k - 1),
                    (j + 1 < ny).then(|| k + nx),
                    (j > 0).then(|| k - nx),
                ];
                for n in nbrs.into_iter().flatten() {
                    if free[n] && label[n] == Self::NONE && scene.segment_is_free(at(i, j), at(n % nx, n / nx), radius)
                    {
                        label[n] = seed as u32;
                        stack.push(n);
                    }
                }
            }
        }
        Self { lo, res, nx, ny, radius, label }
    }

    /// The label of the component with the most lattice points.
    fn largest(&self) -> Option<u32> {
        let mut count = std::collections::HashMap::new();
        for &l in self.label.iter().filter(|&&l| l != Self::NONE) {
            *count.entry(l).or_insert(0usize) += 1;
        }
        count.into_iter().max_by_key(|&(l, n)| (n, std::cmp::Reverse(l))).map(|(l, _)| l)
    }

    /// The component of a free point: that of a surrounding lattice point it sees directly.
    fn component(&self, scene: &Scene, p: Vec2) -> Option<u32> {
        let (fi, fj) =
            (((p.x - self.lo.x) / self.res).floor() as isize, ((p.y - self.lo.y) / self.res).floor() as isize);
        for (di, dj) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (i, j) = (fi + di, fj + dj);
            if i < 0 || j < 0 || i as usize >= self.nx || j as usize >= self.ny {
                continue;
            }
            let k = j as usize * self.nx + i as usize;
            let q = self.lo + Vec2::new(i as f64 * self.res, j as f64 * self.res);
            if self.label[k] != Self::NONE && scene.segment_is_free(p, q, self.radius) {
                return Some(self.label[k]);
            }
        }
        None
    }
}
