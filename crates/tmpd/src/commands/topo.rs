//! `tmpd topo`: winding numbers, taut tether and tangle test of a path.

use anyhow::{Context, Result};
use std::sync::Arc;
use tmpd_topo::{DEFAULT_THRESHOLD, FreeSpace, path_report};

/// Arguments of `tmpd topo`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: super::SceneAndPath,
    /// Tangle threshold W_th.
    #[arg(long, default_value_t = DEFAULT_THRESHOLD)]
    threshold: f64,
    /// Coulomb friction coefficient at the tether's contacts: also report the wrap angle per
    /// obstacle (`wrap_angles`), their sum (`wrap_total`) and the capstan ratio e^{μθ}.
    #[arg(long)]
    mu: Option<f64>,
}

/// Runs `tmpd topo`.
pub fn run(a: Args) -> Result<()> {
    let (scene, path) = a.input.read()?;
    let space = Arc::new(FreeSpace::new(&scene).with_context(|| format!("scene file {}", a.input.scene.display()))?);
    if a.mu.is_some_and(|m| !(m.is_finite() && m >= 0.0)) {
        anyhow::bail!("--mu must be a finite non-negative number");
    }
    let report = path_report(space, &path, a.threshold, a.mu)
        .with_context(|| format!("path file {}", a.input.path.display()))?;
    let out = serde_json::to_value(&report)?;
    println!("{out}");
    Ok(())
}
