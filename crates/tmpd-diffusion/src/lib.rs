//! # tmpd-diffusion — diffusion planning
//!
//! - [`NoiseSchedule`]: MPD's exponential β schedule (T = 25) and the ε-prediction coefficients.
//! - [`Normalizer`]: per-dimension min/max of the data to [-1, 1].
//! - [`guidance`]: collision and smoothness costs with analytic gradients.
//! - [`sample`]: the one guided sampling loop; [`SamplerConfig::mpd`] and [`SamplerConfig::tmpd`]
//!   are its two schedules. The network plugs in through [`Denoiser`]; the planners take a
//!   [`Prior`] (the network with its schedule and normaliser).
//!
//! - [`TemporalUnet`]: MPD's temporal U-Net on candle; [`train`]: its DDPM training;
//!   [`DiffusionModel`]: a trained model from disk; [`MpdPlanner`], [`TmpdPlanner`]: the
//!   diffusion planners.
//! - [`PlannerKind`]: the registry of every planner (classical and diffusion): names, construction
//!   from settings, the benchmark's robot radius.
//! - [`ScriptedPrior`]: a prior with no network whose samples are scripted paths (tests of the
//!   planners' logic).
//! - [`kernels`]: the fast CPU convolution and GroupNorm + Mish behind the network.

mod error;
pub mod guidance;
pub mod kernels;
pub mod model;
mod model_file;
mod normalize;
mod planners;
pub mod registry;
mod sampler;
mod schedule;
mod scripted;
pub mod train;

pub use error::DiffusionError;
pub use model::{TemporalUnet, UnetConfig};
pub use model_file::{DiffusionModel, ModelConfig};
pub use normalize::Normalizer;
pub use planners::{Candidates, MpdConfig, MpdPlanner, TmpdConfig, TmpdDecision, TmpdPlanner, retrace_prefixes};
pub use registry::{PlannerKind, VetoKind};
pub use sampler::{Denoiser, Prior, SampleRequest, Sampled, SamplerConfig, sample, sample_batch, standard_normal};
pub use schedule::{MAX_BETA, NoiseSchedule, ScheduleConfig};
pub use scripted::ScriptedPrior;
