//! The diffusion model: the shipped default (trained on `dense2d`, embedded in `tmpd-diffusion`) or a
//! file from `tmpd train`.

use anyhow::{Context, Result};
use std::path::Path;
use std::sync::Arc;
use tmpd_diffusion::DiffusionModel;

/// Loads `file` (`model.safetensors` with its `model.json` beside it), or the shipped model; on
/// the fast convolutions where `fast` (`--fast-kernels`, see `DiffusionModel::with_fast_kernels`).
pub fn load(file: Option<&Path>, fast: bool) -> Result<Arc<DiffusionModel>> {
    let model = match file {
        None => DiffusionModel::shipped().context("the shipped model")?,
        Some(file) => {
            let (weights, json) = read_files(file)?;
            DiffusionModel::from_bytes(&weights, &json).with_context(|| format!("invalid model {}", file.display()))?
        }
    };
    Ok(Arc::new(if fast { model.with_fast_kernels() } else { model }))
}

/// The bytes of `file` (`model.safetensors`) and the text of the `model.json` beside it.
pub fn read_files(file: &Path) -> Result<(Vec<u8>, String)> {
    Ok(tmpd_io::read_model_files(file)?)
}
