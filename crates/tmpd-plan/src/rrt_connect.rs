//! RRTConnect (Kuffner & LaValle 2000) for a 2D point robot with exact edge checks; MPD's
//! parameters as defaults (reference README, "Expert data").

use crate::tree::{Tree, steer};
use crate::{PlanError, PlanOutcome, PlanRequest, PlanStats, Planner, StopCondition};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use tmpd_geom::{Scene, Vec2};

/// RRTConnect parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RrtConnectConfig {
    /// Longest extension of one step (MPD: 0.3).
    pub max_extension: f64,
    /// Iteration limit (MPD: 10 000); the stop condition may lower it.
    pub max_iterations: usize,
}

impl Default for RrtConnectConfig {
    fn default() -> Self {
        Self { max_extension: 0.3, max_iterations: 10_000 }
    }
}

/// The RRTConnect planner.
#[derive(Clone, Debug, Default)]
pub struct RrtConnect {
    /// Parameters.
    pub cfg: RrtConnectConfig,
}

enum Extend {
    Trapped,
    Advanced(usize),
    Reached(usize),
}

/// A uniform sample of the robot's valid region of the bounds.
pub(crate) fn sample_in_bounds(scene: &Scene, radius: f64, rng: &mut dyn Rng) -> Vec2 {
    let (lo, hi) = (scene.bounds.min, scene.bounds.max);
    Vec2::new(rng.random_range(lo.x + radius..=hi.x - radius), rng.random_range(lo.y + radius..=hi.y - radius))
}

fn extend(tree: &mut Tree, q: Vec2, req: &PlanRequest, step: f64) -> Extend {
    let n = tree.nearest(q);
    let from = tree.point(n);
    let to = steer(from, q, step);
    if !req.scene.segment_is_free(from, to, req.robot_radius) {
        return Extend::Trapped;
    }
    let i = tree.add(to, n);
    if to == q { Extend::Reached(i) } else { Extend::Advanced(i) }
}

impl Planner for RrtConnect {
    fn name(&self) -> &'static str {
        "rrt-connect"
    }

    fn settings(&self) -> serde_json::Value {
        serde_json::to_value(&self.cfg).unwrap_or_default()
    }

    fn plan(&mut self, req: &PlanRequest, stop: &StopCondition, rng: &mut dyn Rng) -> Result<PlanOutcome, PlanError> {
        req.validate()?;
        crate::planner::check_positive("max_extension", self.cfg.max_extension, false)?;
        let clock = stop.start();
        let (mut a, mut b) = (Tree::new(req.start), Tree::new(req.goal));
        let mut a_is_start = true;
        let step = self.cfg.max_extension;
        let mut it = 0;
        while it < self.cfg.max_iterations && !clock.should_stop(it) {
            it += 1;
            let q = sample_in_bounds(req.scene, req.robot_radius, rng);
            let new = match extend(&mut a, q, req, step) {
                Extend::Trapped => None,
                Extend::Advanced(i) | Extend::Reached(i) => Some(i),
            };
            if let Some(i) = new {
                let target = a.point(i);
                let joined = loop {
                    match extend(&mut b, target, req, step) {
                        Extend::Trapped => break None,
                        Extend::Reached(j) => break Some(j),
                        Extend::Advanced(_) => {}
                    }
                };
                if let Some(j) = joined {
                    let mut path = a.path_to(i);
                    let mut back = b.path_to(j);
                    back.reverse();
                    path.extend_from_slice(&back[1..]);
                    if !a_is_start {
                        path.reverse();
                    }
                    let stats = PlanStats::search(clock.elapsed_s(), it, a.len() + b.len());
                    return Ok(PlanOutcome { path, stats, tangle_free: None });
                }
            }
            std::mem::swap(&mut a, &mut b);
            a_is_start = !a_is_start;
        }
        Err(PlanError::Timeout { best: None, iterations: it, time_s: clock.elapsed_s() })
    }
}
