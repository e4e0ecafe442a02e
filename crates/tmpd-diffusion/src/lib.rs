//! # tmpd-diffusion — diffusion planning
//!
//! - [`NoiseSchedule`]: MPD's exponential β schedule (T = 25) and the ε-prediction coefficients.
//! - [`Normalizer`]: per-dimension min/max of the data to [-1, 1].
//! - [`guidance`]: collision and smoothness costs with analytic gradients.
//! - [`sample`]: the one guided sampling loop; [`SamplerConfig::mpd`] and [`SamplerConfig::tmpd`]
//!   are its two schedules. The network plugs in through [`Denoiser`].
//!
//! Not here yet: the temporal U-Net and its training (next step of this crate).

mod error;
pub mod guidance;
mod normalize;
mod sampler;
mod schedule;

pub use error::DiffusionError;
pub use normalize::Normalizer;
pub use sampler::{Denoiser, SampleRequest, SamplerConfig, sample};
pub use schedule::{MAX_BETA, NoiseSchedule, ScheduleConfig};
