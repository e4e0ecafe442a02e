//! The MPD planner (Carvalho et al.): guided diffusion samples on the test scene, then the
//! collision-free one with the least length + smoothness.

use crate::{DiffusionModel, SampleRequest, SamplerConfig, sample};
use rand::Rng;
use std::sync::Arc;
use tmpd_geom::{Vec2, polyline_length};
use tmpd_plan::{PlanError, PlanOutcome, PlanRequest, PlanStats, Planner, StopCondition};

/// Σ‖Δ²q‖ / dt² over the waypoints with dt = 1/(H−1): the smoothness metric used everywhere
/// (it fits the paper's magnitudes).
pub fn smoothness(traj: &[Vec2]) -> f64 {
    let dt = 1.0 / (traj.len().max(2) - 1) as f64;
    traj.windows(3).map(|w| (w[2] - w[1] * 2.0 + w[0]).norm()).sum::<f64>() / (dt * dt)
}

/// The MPD planner.
pub struct MpdPlanner {
    /// The trained model.
    pub model: Arc<DiffusionModel>,
    /// The sampling schedule (MPD's by default).
    pub cfg: SamplerConfig,
    /// Weight of smoothness against length when choosing among collision-free samples.
    pub smoothness_weight: f64,
}

impl MpdPlanner {
    /// MPD with its own schedule.
    pub fn new(model: Arc<DiffusionModel>) -> Self {
        Self { model, cfg: SamplerConfig::mpd(), smoothness_weight: 1e-3 }
    }

    /// The guided samples of one query (world coordinates).
    pub fn candidates(&self, req: &PlanRequest, rng: &mut dyn Rng) -> Result<Vec<Vec<Vec2>>, PlanError> {
        let sreq = SampleRequest { scene: req.scene, robot_radius: req.robot_radius, start: req.start, goal: req.goal };
        sample(&*self.model, &self.model.schedule, self.model.normalizer(), &sreq, &self.cfg, rng)
            .map_err(|e| PlanError::NoPath(format!("sampling failed: {e}")))
    }
}

impl Planner for MpdPlanner {
    fn name(&self) -> &'static str {
        "mpd"
    }

    fn plan(&mut self, req: &PlanRequest, stop: &StopCondition, rng: &mut dyn Rng) -> Result<PlanOutcome, PlanError> {
        req.validate()?;
        let clock = stop.start();
        let samples = self.candidates(req, rng)?;
        let free = |t: &Vec<Vec2>| t.windows(2).all(|w| req.scene.segment_is_free(w[0], w[1], req.robot_radius));
        let cost = |t: &Vec<Vec2>| polyline_length(t) + self.smoothness_weight * smoothness(t);
        let best = samples.iter().filter(|t| free(t)).min_by(|a, b| cost(a).total_cmp(&cost(b)));
        let stats =
            PlanStats { time_s: clock.elapsed_s(), iterations: self.cfg.samples, nodes: samples.len(), restarts: 0 };
        match best {
            Some(path) => Ok(PlanOutcome { path: path.clone(), stats }),
            None => Err(PlanError::NoPath(format!("none of the {} samples is collision-free", samples.len()))),
        }
    }
}
