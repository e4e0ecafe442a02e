//! # tmpd-plan — planners
//!
//! - [`Planner`]: the OMPL-style interface — a [`PlanRequest`] (scene, robot radius, start, goal,
//!   optional [`tmpd_topo::TetherState`]), a [`StopCondition`], the caller's seeded RNG, and a
//!   [`PlanOutcome`] or a typed [`PlanError`].
//! - [`RrtConnect`]: bidirectional RRT with exact edge checks.
//! - [`TopoRrt`], [`TopoAstar`]: the paper's topology-aware baselines.
//! - [`backend::select`]: TMPD's topological back-end (Algorithm 1) over any candidate pool.
//! - Expert data (MPD): [`bspline::smooth`] → [`gpmp::optimize`], chained by [`expert_trajectory`];
//!   [`generate_context`] makes one context of the [`Dataset`] (safetensors I/O).

pub mod backend;
mod banded;
pub mod bspline;
mod dataset;
mod error;
mod expert;
pub mod gpmp;
mod planner;
mod rrt_connect;
mod topo_astar;
mod topo_rrt;
mod tree;

pub use backend::{BackendConfig, ClassKey, ClassScore, Selection};
pub use dataset::{ContextData, DataConfig, Dataset, DatasetError, Rejections, generate_context};
pub use error::PlanError;
pub use expert::{ExpertConfig, ExpertReject, expert_trajectory};
pub use planner::{PlanOutcome, PlanRequest, PlanStats, Planner, StopClock, StopCondition};
pub use rrt_connect::{RrtConnect, RrtConnectConfig};
pub use topo_astar::{AstarKey, TopoAstar, TopoAstarConfig};
pub use topo_rrt::{TopoRrt, TopoRrtConfig};
