//! The planner interface, OMPL-style: a request, a stop condition, the caller's RNG, and a typed
//! outcome.

use crate::PlanError;
use rand::Rng;
use serde::Serialize;
use std::time::{Duration, Instant};
use tmpd_geom::{Scene, Vec2};
use tmpd_topo::TetherState;

/// One planning query.
#[derive(Clone, Copy, Debug)]
pub struct PlanRequest<'a> {
    /// The workspace.
    pub scene: &'a Scene,
    /// Collision radius of the robot.
    pub robot_radius: f64,
    /// Where the robot is.
    pub start: Vec2,
    /// Where it must go.
    pub goal: Vec2,
    /// The tether so far (its end must be `start`); `None` for a tether-free query.
    pub tether: Option<&'a TetherState>,
}

impl PlanRequest<'_> {
    /// Checks the start and the goal (bounds and clearance).
    pub fn validate(&self) -> Result<(), PlanError> {
        let r = self.robot_radius;
        if !(self.start.is_finite() && self.scene.point_is_free(self.start, r)) {
            return Err(PlanError::InvalidStart { point: self.start, radius: r });
        }
        if !(self.goal.is_finite() && self.scene.point_is_free(self.goal, r)) {
            return Err(PlanError::InvalidGoal { point: self.goal, radius: r });
        }
        Ok(())
    }
}

/// When a planner must stop: after a wall-clock time and/or a number of iterations.
#[derive(Clone, Copy, Debug, Default)]
pub struct StopCondition {
    /// Wall-clock limit.
    pub max_time: Option<Duration>,
    /// Iteration limit (the planner's own unit: samples, expansions, ...).
    pub max_iterations: Option<usize>,
}

impl StopCondition {
    /// Stop after `seconds`.
    pub fn time(seconds: f64) -> Self {
        Self { max_time: Some(Duration::from_secs_f64(seconds)), max_iterations: None }
    }
    /// Stop after `n` iterations.
    pub fn iterations(n: usize) -> Self {
        Self { max_time: None, max_iterations: Some(n) }
    }
    /// Starts the clock.
    pub fn start(&self) -> StopClock {
        StopClock { cond: *self, started: Instant::now() }
    }
}

/// A started [`StopCondition`].
#[derive(Clone, Copy, Debug)]
pub struct StopClock {
    cond: StopCondition,
    started: Instant,
}

impl StopClock {
    /// Whether the search must stop at iteration `it` (time is read every 64 iterations).
    pub fn should_stop(&self, it: usize) -> bool {
        self.cond.max_iterations.is_some_and(|n| it >= n)
            || (it % 64 == 0 && self.cond.max_time.is_some_and(|t| self.started.elapsed() >= t))
    }
    /// Seconds since the start.
    pub fn elapsed_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}

/// Counters of one planning call.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PlanStats {
    /// Wall-clock time of the call.
    pub time_s: f64,
    /// Iterations (samples, expansions, ...).
    pub iterations: usize,
    /// Nodes in the search structure.
    pub nodes: usize,
    /// Restarts (Topo-RRT).
    pub restarts: usize,
}

/// A found path with its statistics.
#[derive(Clone, Debug)]
pub struct PlanOutcome {
    /// From the start to the goal, collision-free.
    pub path: Vec<Vec2>,
    /// Counters.
    pub stats: PlanStats,
}

/// A motion planner. It takes its randomness from the caller (never a global RNG), so the same
/// seed gives the same result.
pub trait Planner {
    /// Short name (as on the command line).
    fn name(&self) -> &'static str;
    /// Plans from `req.start` to `req.goal`.
    fn plan(&mut self, req: &PlanRequest, stop: &StopCondition, rng: &mut dyn Rng) -> Result<PlanOutcome, PlanError>;
    /// The settings it plans with, as recorded by the benchmarks (`config.json`).
    fn settings(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
}
