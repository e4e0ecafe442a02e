//! The error type of `tmpd-diffusion`.

use crate::PlannerKind;

/// Everything that can go wrong in `tmpd-diffusion`.
#[derive(Debug, thiserror::Error)]
pub enum DiffusionError {
    /// A configuration field (network, schedule, normaliser, training, sampling) holds a value
    /// the code cannot run with.
    #[error("invalid {field} = {value}: {reason}")]
    InvalidConfig {
        /// The field, as spelt in the configuration (`horizon`, `dim_mults`, `batch`, ...).
        field: &'static str,
        /// Its value.
        value: String,
        /// What a valid value is.
        reason: &'static str,
    },
    /// The network is built for trajectories of another length than the data's.
    #[error("the network has horizon {model} but the data has horizon {data}")]
    HorizonMismatch {
        /// Waypoints per trajectory of the network.
        model: usize,
        /// Waypoints per trajectory of the data.
        data: usize,
    },
    /// The training trajectories' values do not fill `trajectories × horizon × 2`.
    #[error("the training data holds {values} values, not {trajectories} trajectories × {horizon} waypoints × 2")]
    DataShape {
        /// Values given.
        values: usize,
        /// Trajectories (context ids) given.
        trajectories: usize,
        /// Waypoints per trajectory.
        horizon: usize,
    },
    /// There is nothing to train on.
    #[error("the training data holds no trajectories")]
    EmptyData,
    /// A training trajectory has a NaN or infinite coordinate (after normalisation).
    #[error("training trajectory {trajectory} has a non-finite coordinate")]
    NonFiniteData {
        /// Its index in the data.
        trajectory: usize,
    },
    /// The network's noise prediction has the wrong number of values.
    #[error("the network returned {found} values, not {expected}")]
    PredictionShape {
        /// `batch × horizon × 2`.
        expected: usize,
        /// What it returned.
        found: usize,
    },
    /// The network predicted a NaN or infinite noise value.
    #[error("the network predicted a non-finite noise value at diffusion step {step}")]
    NonFinitePrediction {
        /// The diffusion step t.
        step: usize,
    },
    /// `model.json` is not a valid model configuration.
    #[error("invalid model config")]
    ModelJson(#[source] serde_json::Error),
    /// Weights or a checkpoint are not a valid safetensors file.
    #[error("not a valid safetensors file")]
    Safetensors(#[source] safetensors::SafeTensorError),
    /// Weights or a checkpoint lack a tensor the network needs.
    #[error("the weights lack tensor {name}")]
    MissingTensor {
        /// Its name (`downs.0.0.blocks.0.block.0.weight`, `adam_m.…` in a checkpoint).
        name: String,
    },
    /// A tensor of the weights or a checkpoint has another shape than the network's.
    #[error("tensor {name} has shape {found:?}, the network needs {expected:?}")]
    TensorShape {
        /// Its name.
        name: String,
        /// The network's shape.
        expected: Vec<usize>,
        /// The file's shape.
        found: Vec<usize>,
    },
    /// The tensor library failed.
    #[error("network computation failed")]
    Candle(#[from] candle_core::Error),
    /// No planner of the registry has this name.
    #[error("unknown planner '{name}' (known: {})", PlannerKind::names())]
    UnknownPlanner {
        /// The name given.
        name: String,
    },
    /// A list names a planner twice.
    #[error("planner '{name}' is listed twice")]
    DuplicatePlanner {
        /// The name.
        name: String,
    },
    /// A list names no planner.
    #[error("no planner given")]
    NoPlanner,
    /// A diffusion planner was asked for without a model.
    #[error("planner {planner} needs a diffusion model")]
    NeedsModel {
        /// The planner.
        planner: PlannerKind,
    },
    /// A planner's settings are not a JSON object.
    #[error("the settings of {planner} must be a JSON object, got {got}")]
    SettingsNotAnObject {
        /// The planner.
        planner: PlannerKind,
        /// What was given.
        got: serde_json::Value,
    },
    /// A planner's settings name an unknown field or give a value of the wrong type.
    #[error("invalid settings for {planner}")]
    InvalidSetting {
        /// The planner.
        planner: PlannerKind,
        /// serde's account (it names the field).
        source: serde_json::Error,
    },
}

impl DiffusionError {
    /// A [`DiffusionError::InvalidConfig`] of `field` with `value`.
    pub(crate) fn invalid(field: &'static str, value: impl std::fmt::Debug, reason: &'static str) -> Self {
        Self::InvalidConfig { field, value: format!("{value:?}"), reason }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_can_be_boxed_into_a_plan_error() {
        fn boxable<E: std::error::Error + Send + Sync + 'static>() {}
        boxable::<DiffusionError>();
    }
}
