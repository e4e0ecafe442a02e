//! # tmpd-bench — benchmarks
//!
//! - [`lifelong`]: one lifelong tethered-navigation trial of one planner ([`lifelong::run_trial`]),
//!   self-contained records ([`lifelong::TrialRecord`]).
//! - [`runner`]: trials × planners in parallel, resumable from `trials.jsonl`.
//! - [`report`]: the paper's metrics and tables.
//! - [`figures`]: the paper's Fig. 4 and Fig. 5; [`render`]: pictures (plotters, SVG or PNG).
//! - [`BenchError`]: what can go wrong, by cause.
//! - [`tether`]: the physical cable replayed over trials (agreement with the tether model).

mod error;
pub mod figures;
pub mod lifelong;
pub mod ompl;
pub mod render;
pub mod report;
pub mod runner;
pub mod tether;
pub mod view;

pub use error::BenchError;
pub use lifelong::{LifelongConfig, StepRecord, TrialRecord, run_trial};
pub use runner::{RunSpec, Shard, merge, run};
pub use tmpd_diffusion::PlannerKind;
