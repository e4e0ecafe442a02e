//! The error type of `tmpd-diffusion`.

/// Everything that can go wrong in `tmpd-diffusion`.
#[derive(Debug, thiserror::Error)]
pub enum DiffusionError {
    /// An invalid configuration value.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// The network failed or returned something unusable.
    #[error("model: {0}")]
    Model(String),
}
