//! The error type of `tmpd-plan`: why a planner returned no path, with fields that say what
//! happened (tests and front ends match on the variant, never on the message).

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
    /// The robot radius is negative or not finite.
    #[error("the robot radius {radius} is not a finite non-negative number")]
    InvalidRadius {
        /// The radius given.
        radius: f64,
    },
    /// A planner setting holds a value it cannot plan with.
    #[error("invalid setting {field} = {value}: {expected}")]
    InvalidSetting {
        /// The field, as spelt in the settings (`resolution`, `key.tolerance`, ...).
        field: &'static str,
        /// Its value.
        value: f64,
        /// What a valid value is.
        expected: &'static str,
    },
    /// The tether of the request does not end at the start.
    #[error("the tether ends at ({x}, {y}), not at the start", x = end.x, y = end.y)]
    TetherNotAtStart {
        /// Where the tether ends.
        end: Vec2,
    },
    /// The stop condition ended the search first; `best` is the best result so far, if any (for
    /// TMPD: the back-end's best-scored candidate, which tangles).
    #[error("no path found before the stop condition ({iterations} iterations, {time_s:.3} s)")]
    Timeout {
        /// Best path found so far (it may not reach the goal, or may tangle).
        best: Option<Vec<Vec2>>,
        /// Iterations done, in the planner's unit (samples, expansions, batches).
        iterations: usize,
        /// Time spent.
        time_s: f64,
    },
    /// The tether is already longer than the length budget at the start: no path keeps within it.
    #[error("the taut tether is {length:.4} long at the start, over the tether length budget {limit}")]
    TetherTooLong {
        /// Its length.
        length: f64,
        /// The budget.
        limit: f64,
    },
    /// A graph search expanded every tangle-free state it could reach without finding the goal.
    #[error("no tangle-free path: the search exhausted its {states} reachable states ({expanded} expanded)")]
    SearchExhausted {
        /// States expanded.
        expanded: usize,
        /// States created.
        states: usize,
    },
    /// A sampling-based planner spent its trees (restarts) without a path.
    #[error("no tangle-free path after {trees} trees of {iterations_per_tree} iterations")]
    TreesExhausted {
        /// Trees grown.
        trees: usize,
        /// Iterations per tree.
        iterations_per_tree: usize,
    },
    /// None of the diffusion samples is collision-free.
    #[error("none of the {samples} samples of {batches} batches is collision-free")]
    NoFreeSample {
        /// Batches drawn.
        batches: usize,
        /// Samples drawn.
        samples: usize,
    },
    /// A candidate handed to the back-end has no points.
    #[error("candidate {index} has no points")]
    EmptyCandidate {
        /// Its index in the candidate list.
        index: usize,
    },
    /// The generative model failed (its own error type is the source).
    #[error("the model failed")]
    Model(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The tether state could not be updated (the path is invalid for the topology).
    #[error(transparent)]
    Topo(#[from] tmpd_topo::TopoError),
}
