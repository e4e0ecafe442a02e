//! A trained model on disk: `model.safetensors` (EMA weights) and `model.json` (network shape,
//! schedule, normaliser, training record), loaded with typed errors that name the missing or
//! misshapen tensor; and the reading of named tensors that training checkpoints share.

use crate::model::InferenceUnet;
use crate::{Denoiser, DiffusionError, NoiseSchedule, Normalizer, Prior, ScheduleConfig, TemporalUnet, UnetConfig};
use candle_core::safetensors::Load;
use candle_core::{DType, Device, Shape, Tensor};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::Mutex;

/// The named tensors of safetensors bytes, on the CPU.
pub(crate) fn read_tensors(bytes: &[u8]) -> Result<HashMap<String, Tensor>, DiffusionError> {
    let st = safetensors::SafeTensors::deserialize(bytes).map_err(DiffusionError::Safetensors)?;
    st.tensors().into_iter().map(|(name, view)| Ok((name, view.load(&Device::Cpu)?))).collect()
}

/// Tensor `name` of `tensors` as f32, if it has the shape `expected`.
pub(crate) fn tensor_for(
    tensors: &HashMap<String, Tensor>,
    name: &str,
    expected: &[usize],
) -> Result<Tensor, DiffusionError> {
    let t = tensors.get(name).ok_or_else(|| DiffusionError::MissingTensor { name: name.into() })?;
    if t.dims() != expected {
        return Err(DiffusionError::TensorShape {
            name: name.into(),
            expected: expected.to_vec(),
            found: t.dims().to_vec(),
        });
    }
    Ok(t.to_dtype(DType::F32)?)
}

/// A weights file as the network's `VarBuilder` reads it. candle's own errors name a missing or
/// misshapen tensor only in prose, so the first such failure is kept here as a typed error.
struct Weights {
    tensors: HashMap<String, Tensor>,
    failure: Mutex<Option<DiffusionError>>,
}

impl Weights {
    /// The typed error behind `e`, if it came from a tensor lookup here.
    fn error(&self, e: candle_core::Error) -> DiffusionError {
        self.failure.lock().ok().and_then(|mut f| f.take()).unwrap_or(DiffusionError::Candle(e))
    }
}

impl candle_nn::var_builder::SimpleBackend for &Weights {
    fn get(&self, s: Shape, name: &str, _: candle_nn::Init, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        match tensor_for(&self.tensors, name, s.dims()) {
            Ok(t) => t.to_dtype(dtype)?.to_device(dev),
            Err(e) => {
                let message = e.to_string();
                if let Ok(mut f) = self.failure.lock() {
                    f.get_or_insert(e);
                }
                Err(candle_core::Error::Msg(message))
            }
        }
    }

    fn get_unchecked(&self, name: &str, dtype: DType, dev: &Device) -> candle_core::Result<Tensor> {
        let t = self.tensors.get(name).ok_or_else(|| candle_core::Error::CannotFindTensor { path: name.into() })?;
        t.to_dtype(dtype)?.to_device(dev)
    }

    fn contains_tensor(&self, name: &str) -> bool {
        self.tensors.contains_key(name)
    }
}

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

impl ModelConfig {
    /// Checks the network shape, the schedule and the normaliser (see their `validate`).
    pub fn validate(&self) -> Result<(), DiffusionError> {
        self.unet.validate()?;
        self.schedule.validate()?;
        self.normalizer.validate()
    }
}

const SHIPPED_WEIGHTS: &[u8] = include_bytes!("../../../models/dense2d.safetensors");
const SHIPPED_CONFIG: &str = include_str!("../../../models/dense2d.json");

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
    /// Loads from the bytes of `model.safetensors` and the text of `model.json`; the config is
    /// validated before any tensor is read, and every tensor against the network's shape.
    pub fn from_bytes(weights: &[u8], config_json: &str) -> Result<Self, DiffusionError> {
        let config: ModelConfig = serde_json::from_str(config_json).map_err(DiffusionError::ModelJson)?;
        config.validate()?;
        let weights = Weights { tensors: read_tensors(weights)?, failure: Mutex::new(None) };
        let vb = VarBuilder::from_backend(Box::new(&weights), DType::F32, Device::Cpu);
        let net = TemporalUnet::new(&config.unet, vb).map_err(|e| weights.error(e))?;
        let net = InferenceUnet::new(&net)?;
        let schedule = NoiseSchedule::exponential(&config.schedule);
        Ok(Self { config, schedule, net })
    }

    /// The shipped model (`models/dense2d.*`: trained by `tmpd train` on the `dense2d` expert data),
    /// embedded in the library so that every front end plans with it and nothing is downloaded.
    pub fn shipped() -> Result<Self, DiffusionError> {
        Self::from_bytes(SHIPPED_WEIGHTS, SHIPPED_CONFIG)
    }

    /// The same model with its network on the fast convolutions (Winograd's F(4, 5) and the
    /// direct SIMD kernels; see [`InferenceUnet::with_fast_kernels`]): its forward 1.3–1.6×
    /// faster where the CPU has AVX2 or AVX-512, its sums in another order than the default GEMM
    /// paths', so plans differ from the default's at the float level (the benchmark tables keep
    /// the default, which regenerates them to the bit).
    pub fn with_fast_kernels(mut self) -> Self {
        self.net = self.net.with_fast_kernels();
        self
    }

    /// Whether the network runs on the fast convolutions ([`Self::with_fast_kernels`]).
    pub fn fast_kernels(&self) -> bool {
        self.net.fast_kernels()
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
        Ok(self.net.forward(x, batch, t)?)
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
