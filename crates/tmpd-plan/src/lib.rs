//! # tmpd-plan — planners
//!
//! - [`Planner`]: the OMPL-style interface — a [`PlanRequest`] (scene, robot radius, start, goal,
//!   optional [`tmpd_topo::TetherState`]), a [`StopCondition`], the caller's seeded RNG, and a
//!   [`PlanOutcome`] or a typed [`PlanError`].
//! - [`RrtConnect`]: bidirectional RRT with exact edge checks.
//! - [`TopoRrt`], [`TopoAstar`]: the paper's topology-aware baselines.
//! - [`TopoVg`]: the shortest tangle-free path on the [`TangentGraph`] (exact up to the drawn arcs).
//! - [`backend::select`]: TMPD's topological back-end (Algorithm 1) over any candidate pool.
//!
//! The expert-data pipeline (B-spline, GPMP, dataset) lives in `tmpd-expert`.

pub mod backend;
mod error;
mod planner;
mod query;
mod rrt_connect;
mod tangent_graph;
mod topo_astar;
mod topo_rrt;
mod topo_vg;
mod tree;

pub use backend::{BackendConfig, ClassScore, Selection};
pub use error::PlanError;
pub use planner::{PlanOutcome, PlanRequest, PlanStats, Planner, StopClock, StopCondition};
pub use query::{QueryReport, judge};
pub use rrt_connect::{RrtConnect, RrtConnectConfig};
pub use tangent_graph::TangentGraph;
pub use tmpd_topo::CapstanVeto;
pub use topo_astar::{TopoAstar, TopoAstarConfig};
pub use topo_rrt::{TopoRrt, TopoRrtConfig};
pub use topo_vg::{TopoVg, TopoVgConfig};
