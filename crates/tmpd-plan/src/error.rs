//! The error type of `tmpd-plan`.

use tmpd_geom::Vec2;

/// Why a planner returned no path.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The start is in collision or outside the bounds.
    #[error("the start ({x}, {y}) is in collision or outside the bounds (robot radius {radius})", x = point.x, y = point.y)]
    InvalidStart {
        /// The start.
        point: Vec2,
        /// The robot radius used.
        radius: f64,
    },
    /// The goal is in collision or outside the bounds.
    #[error("the goal ({x}, {y}) is in collision or outside the bounds (robot radius {radius})", x = point.x, y = point.y)]
    InvalidGoal {
        /// The goal.
        point: Vec2,
        /// The robot radius used.
        radius: f64,
    },
    /// The stop condition ended the search first; `best` is the best partial result, if any.
    #[error("no path found before the stop condition ({iterations} iterations, {time_s:.3} s)")]
    Timeout {
        /// Best path found so far (it may not reach the goal).
        best: Option<Vec<Vec2>>,
        /// Iterations done.
        iterations: usize,
        /// Time spent.
        time_s: f64,
    },
    /// The search space was exhausted: no path exists under the planner's constraints.
    #[error("no path exists ({0})")]
    NoPath(String),
    /// The tether state could not be updated (the path is invalid for the topology).
    #[error(transparent)]
    Topo(#[from] tmpd_topo::TopoError),
}
