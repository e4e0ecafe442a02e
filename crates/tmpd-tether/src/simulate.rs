//! Simulating an executed path: the cable follows it, settles, and is checked against the model.

use crate::{Agreement, Cable, CableConfig, TetherError, agreement};
use serde::Serialize;
use std::sync::Arc;
use tmpd_geom::{Scene, Vec2};
use tmpd_topo::{FreeSpace, TetherState};

/// The outcome of one simulated path (or one step of a trial).
#[derive(Clone, Debug, Serialize)]
pub struct SimReport {
    /// The settled cable's exact homotopy class equals the taut tether's.
    pub agrees: bool,
    /// Hausdorff distance between the settled cable and the taut tether (m).
    pub hausdorff: f64,
    /// Substeps simulated.
    pub steps: u64,
    /// Simulated time (s).
    pub sim_time_s: f64,
    /// Wall-clock time of the stop (s): the motion, the settle and the check against the model;
    /// not the pull test, which has its own ([`SimReport::pull_wall_time_s`]).
    pub wall_time_s: f64,
    /// Whether the settle phase came to rest.
    pub settled: bool,
    /// Rest length paid out at the end (m).
    pub cable_length: f64,
    /// Length of the taut tether (m).
    pub taut_length: f64,
    /// Smallest segment–obstacle distance seen during the whole run (m; ≥ 0: never inside).
    pub min_clearance: f64,
    /// Whether the winch ran out of cable.
    pub length_limited: bool,
    /// The settled cable, anchor → robot.
    pub cable: Vec<[f64; 2]>,
    /// With friction: the simulated `T_robot / T_base` (issue 20) of the settled cable's pull test
    /// ([`Cable::pull_test`]: its base held at 10 N, the robot end pulled 5 cm on at 5 cm/s);
    /// `None` where the pull would enter an obstacle.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tension_ratio: Option<f64>,
    /// With friction: the pull test's wall-clock time (s; its second of simulated time is not in
    /// `sim_time_s`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pull_wall_time_s: Option<f64>,
    /// With friction: `e^{μθ}` of the taut tether at the stop, the capstan equation's prediction.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capstan_ratio: Option<f64>,
}

/// The pull test's base tension (N), distance (m) and speed (m/s): the capstan check's.
const PULL: (f64, f64, f64) = (10.0, 0.05, 0.05);

/// Simulates the robot executing `path` (from the anchor `path[0]`), segment by segment
/// (`breaks`: indices into `path` where the robot stops and the cable settles; the end always
/// does). `frame(cable)` sees every substep (for animations). Returns one report per stop.
pub fn simulate(
    scene: &Scene,
    path: &[Vec2],
    breaks: &[usize],
    cfg: &CableConfig,
    frame: &mut dyn FnMut(&Cable),
) -> Result<Vec<SimReport>, TetherError> {
    let anchor = *path.first().ok_or(TetherError::EmptyPath)?;
    let space = Arc::new(FreeSpace::new(scene).map_err(TetherError::Topology)?);
    let mut tether = TetherState::new(space, anchor).map_err(TetherError::Topology)?;
    let mut cable = Cable::new(scene, anchor, cfg)?;
    let mut stops: Vec<usize> = breaks.iter().copied().filter(|&b| b > 0 && b < path.len() - 1).collect();
    stops.push(path.len() - 1);
    stops.sort_unstable();
    stops.dedup();
    let mut from = 0;
    let mut reports = Vec::new();
    for &to in &stops {
        let t0 = std::time::Instant::now();
        let (steps0, time0) = (cable.steps(), cable.time());
        let part = &path[from..=to];
        tether.extend(&part[1..]).map_err(TetherError::Topology)?;
        cable.reset_min_clearance();
        cable.follow(part, frame)?;
        let settle = cable.settle(frame);
        let Agreement { agrees, hausdorff } = agreement(cable.points(), &tether)?;
        let wall_time_s = t0.elapsed().as_secs_f64();
        let (tension_ratio, pull_wall_time_s) = if cfg.friction > 0.0 {
            let t1 = std::time::Instant::now();
            (cable.pull_test(scene, PULL.0, PULL.1, PULL.2), Some(t1.elapsed().as_secs_f64()))
        } else {
            (None, None)
        };
        reports.push(SimReport {
            agrees,
            hausdorff,
            steps: cable.steps() - steps0,
            sim_time_s: cable.time() - time0,
            wall_time_s,
            settled: settle.converged,
            cable_length: cable.length(),
            taut_length: tether.taut_length(),
            min_clearance: cable.min_clearance(),
            length_limited: cable.length_limited(),
            cable: cable.points().iter().map(|p| [p.x, p.y]).collect(),
            tension_ratio,
            pull_wall_time_s,
            capstan_ratio: (cfg.friction > 0.0).then(|| tether.capstan_ratio(cfg.friction)),
        });
        from = to;
    }
    Ok(reports)
}
