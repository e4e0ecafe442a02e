//! The diffusion model: the shipped default (trained on `dense2d`, embedded in the binary) or a
//! file from `tmpd train`.

use anyhow::{Context, Result};
use std::path::Path;
use std::sync::Arc;
use tmpd_diffusion::DiffusionModel;

const DEFAULT_WEIGHTS: &[u8] = include_bytes!("../../../models/dense2d.safetensors");
const DEFAULT_CONFIG: &str = include_str!("../../../models/dense2d.json");

/// Loads `file` (`model.safetensors` with its `model.json` beside it), or the shipped model.
pub fn load(file: Option<&Path>) -> Result<Arc<DiffusionModel>> {
    let Some(file) = file else {
        return Ok(Arc::new(DiffusionModel::from_bytes(DEFAULT_WEIGHTS, DEFAULT_CONFIG).context("the shipped model")?));
    };
    let (weights, json) = read_files(file)?;
    Ok(Arc::new(
        DiffusionModel::from_bytes(&weights, &json).with_context(|| format!("invalid model {}", file.display()))?,
    ))
}

/// The bytes of `file` (`model.safetensors`) and the text of the `model.json` beside it.
pub fn read_files(file: &Path) -> Result<(Vec<u8>, String)> {
    let weights = std::fs::read(file).with_context(|| format!("cannot read model file {}", file.display()))?;
    let json_path = file.with_extension("json");
    let json = std::fs::read_to_string(&json_path)
        .with_context(|| format!("cannot read model config {}", json_path.display()))?;
    Ok((weights, json))
}
