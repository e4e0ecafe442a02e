//! # tmpd-expert — the expert data of MPD
//!
//! - [`expert_trajectory`]: one expert trajectory, RRTConnect → [`bspline::smooth`] (a clamped cubic
//!   B-spline) → [`gpmp::optimize`] (GPMP), kept only when it is collision-free between waypoints.
//! - [`ContextGenerator`] (or [`generate_context`]): one context, a start/goal pair and its
//!   trajectories, of the [`Dataset`], which reads and writes safetensors. Every draw has a bound;
//!   what could not be found is a [`DatasetError`].

mod banded;
pub mod bspline;
mod dataset;
mod expert;
pub mod gpmp;

pub use dataset::{ContextData, ContextGenerator, DataConfig, Dataset, DatasetError, Rejections, generate_context};
pub use expert::{ExpertConfig, ExpertReject, expert_trajectory};
