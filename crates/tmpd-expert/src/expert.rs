//! The expert pipeline of MPD: RRTConnect → clamped cubic B-spline (64 points) → GPMP, keeping
//! only trajectories that are collision-free between waypoints (exact segment tests).

use crate::bspline::{BSplineConfig, smooth};
use crate::gpmp::{GpmpConfig, optimize};
use rand::Rng;
use serde::{Deserialize, Serialize};
use tmpd_geom::{Scene, Vec2};
use tmpd_plan::{PlanRequest, Planner, RrtConnect, RrtConnectConfig, StopCondition};

/// Parameters of the expert pipeline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExpertConfig {
    /// Waypoints per trajectory (the paper's horizon H).
    pub horizon: usize,
    /// Clearance every stored trajectory keeps from the obstacles: the benchmark's robot radius,
    /// 0.05 (MPD keeps 0.03; a model trained on that passes gaps the benchmark's robot cannot). On
    /// dense2d it splits the free space into pockets; the dataset draws start/goal pairs within one.
    pub robot_radius: f64,
    /// RRTConnect parameters.
    pub rrt: RrtConnectConfig,
    /// Smoothing parameters.
    pub bspline: BSplineConfig,
    /// GPMP parameters.
    pub gpmp: GpmpConfig,
}

impl Default for ExpertConfig {
    fn default() -> Self {
        Self {
            horizon: 64,
            robot_radius: 0.05,
            rrt: RrtConnectConfig::default(),
            bspline: BSplineConfig::default(),
            gpmp: GpmpConfig::default(),
        }
    }
}

/// Why one expert attempt produced no trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExpertReject {
    /// RRTConnect found no path within its iterations.
    NoRrtPath,
    /// The optimised trajectory collides somewhere between waypoints.
    Collision,
}

/// One expert trajectory from `start` to `goal`: `horizon` waypoints, collision-free.
pub fn expert_trajectory(
    scene: &Scene,
    start: Vec2,
    goal: Vec2,
    cfg: &ExpertConfig,
    rng: &mut dyn Rng,
) -> Result<Vec<Vec2>, ExpertReject> {
    let req = PlanRequest { scene, robot_radius: cfg.robot_radius, start, goal, tether: None };
    let mut rrt = RrtConnect { cfg: cfg.rrt.clone() };
    let path = rrt.plan(&req, &StopCondition::default(), rng).map_err(|_| ExpertReject::NoRrtPath)?.path;
    let smooth = smooth(&path, cfg.horizon, &cfg.bspline);
    let traj = optimize(scene, cfg.robot_radius, &smooth, &cfg.gpmp);
    let free = traj.iter().all(|p| p.is_finite())
        && traj.windows(2).all(|w| scene.segment_is_free(w[0], w[1], cfg.robot_radius));
    if free { Ok(traj) } else { Err(ExpertReject::Collision) }
}
