//! A trained model on disk: `model.safetensors` (EMA weights) and `model.json` (network shape,
//! schedule, normaliser, training record), loaded with clear errors.

use crate::model::InferenceUnet;
use crate::{Denoiser, DiffusionError, NoiseSchedule, Normalizer, Prior, ScheduleConfig, TemporalUnet, UnetConfig};
use candle_core::{DType, Device};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

/// `model.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Network shape.
    pub unet: UnetConfig,
    /// Noise schedule.
    pub schedule: ScheduleConfig,
    /// World ↔ model coordinates.
    pub normalizer: Normalizer,
    /// How it was trained (free-form record: steps, losses, time, data hash).
    #[serde(default)]
    pub training: serde_json::Value,
}

/// A loaded model: the network, its schedule and normaliser.
pub struct DiffusionModel {
    /// The configuration it was loaded with.
    pub config: ModelConfig,
    /// The schedule.
    pub schedule: NoiseSchedule,
    /// The network, its weights laid out for sampling (see [`InferenceUnet`]).
    net: InferenceUnet,
}

impl DiffusionModel {
    /// Loads from the bytes of `model.safetensors` and the text of `model.json`.
    pub fn from_bytes(weights: &[u8], config_json: &str) -> Result<Self, DiffusionError> {
        let config: ModelConfig =
            serde_json::from_str(config_json).map_err(|e| DiffusionError::Model(format!("model config: {e}")))?;
        let device = Device::Cpu;
        let vb = VarBuilder::from_buffered_safetensors(weights.to_vec(), DType::F32, &device)
            .map_err(|e| DiffusionError::Model(format!("model weights are not a valid safetensors file: {e}")))?;
        let net = TemporalUnet::new(&config.unet, vb)
            .map_err(|e| DiffusionError::Model(format!("model weights do not match the network in the config: {e}")))?;
        let net = InferenceUnet::new(&net).map_err(|e| DiffusionError::Model(format!("model weights: {e}")))?;
        let schedule = NoiseSchedule::exponential(&config.schedule);
        Ok(Self { config, schedule, net })
    }

    /// The normaliser.
    pub fn normalizer(&self) -> &Normalizer {
        &self.config.normalizer
    }
}

impl Denoiser for DiffusionModel {
    fn horizon(&self) -> usize {
        self.config.unet.horizon
    }

    fn predict_noise(&self, x: &[f32], batch: usize, t: usize) -> Result<Vec<f32>, DiffusionError> {
        self.net.forward(x, batch, t).map_err(|e| DiffusionError::Model(e.to_string()))
    }
}

impl Prior for DiffusionModel {
    fn schedule(&self) -> &NoiseSchedule {
        &self.schedule
    }

    fn normalizer(&self) -> &Normalizer {
        &self.config.normalizer
    }
}
