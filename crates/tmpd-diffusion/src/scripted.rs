//! A prior with no network, for checking the planners' logic: it predicts the noise ε that makes
//! x̂₀ a scripted path — a known route for a registered start/goal pair, else the straight line
//! between the sample's two (inpainted) ends — so its samples are those paths and a query
//! succeeds or fails on cue.

use crate::{Denoiser, DiffusionError, NoiseSchedule, Normalizer, Prior, ScheduleConfig};
use tmpd_geom::Vec2;

/// The scripted prior.
pub struct ScriptedPrior {
    schedule: NoiseSchedule,
    normalizer: Normalizer,
    horizon: usize,
    /// (start, goal, route of `horizon` points in model coordinates).
    routes: Vec<(Vec2, Vec2, Vec<[f64; 2]>)>,
}

impl ScriptedPrior {
    /// Straight lines of `horizon` waypoints (at least 2), in a workspace normalised from [-1, 1]².
    pub fn straight(horizon: usize) -> Self {
        let horizon = horizon.max(2);
        Self {
            schedule: NoiseSchedule::exponential(&ScheduleConfig::default()),
            normalizer: Normalizer { min: [-1.0, -1.0], max: [1.0, 1.0] },
            horizon,
            routes: Vec::new(),
        }
    }

    /// Adds a route: a sample from its first point to its last becomes the route. Routes of
    /// another length than the horizon are ignored.
    pub fn with_route(mut self, route: &[Vec2]) -> Self {
        if let (Some(&a), Some(&b), true) = (route.first(), route.last(), route.len() == self.horizon) {
            let pts = route.iter().map(|&p| self.normalizer.normalize(p)).collect();
            self.routes.push((a, b, pts));
        }
        self
    }
}

impl Denoiser for ScriptedPrior {
    fn horizon(&self) -> usize {
        self.horizon
    }

    fn predict_noise(&self, x: &[f32], batch: usize, t: usize) -> Result<Vec<f32>, DiffusionError> {
        let h = self.horizon;
        let (a, b) = self.schedule.forward_coefficients(t);
        let mut eps = vec![0.0; x.len()];
        for (i, tr) in x.chunks_exact(h * 2).take(batch).enumerate() {
            let end = |k: usize| self.normalizer.unnormalize([tr[k * 2] as f64, tr[k * 2 + 1] as f64]);
            let (s, g) = (end(0), end(h - 1));
            let route = self.routes.iter().find(|r| r.0.dist(s) < 1e-4 && r.1.dist(g) < 1e-4);
            for j in 0..h {
                for d in 0..2 {
                    let target = match route {
                        Some(r) => r.2[j][d],
                        None => tr[d] as f64 + (tr[(h - 1) * 2 + d] - tr[d]) as f64 * j as f64 / (h - 1) as f64,
                    };
                    eps[i * h * 2 + j * 2 + d] = ((tr[j * 2 + d] as f64 - a * target) / b) as f32;
                }
            }
        }
        Ok(eps)
    }
}

impl Prior for ScriptedPrior {
    fn schedule(&self) -> &NoiseSchedule {
        &self.schedule
    }

    fn normalizer(&self) -> &Normalizer {
        &self.normalizer
    }
}
