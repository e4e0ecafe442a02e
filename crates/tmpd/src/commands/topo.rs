//! `tmpd topo`: winding numbers, taut tether and tangle test of a path.

use anyhow::{Context, Result};
use serde_json::json;
use std::sync::Arc;
use tmpd_geom::polyline_length;
use tmpd_topo::{Barrier, DEFAULT_THRESHOLD, FreeSpace, TetherState, is_tangled, max_abs, winding_vector};

/// Arguments of `tmpd topo`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: super::SceneAndPath,
    /// Tangle threshold W_th.
    #[arg(long, default_value_t = DEFAULT_THRESHOLD)]
    threshold: f64,
}

/// Runs `tmpd topo`.
pub fn run(a: Args) -> Result<()> {
    let (scene, path) = a.input.read()?;
    let space = Arc::new(FreeSpace::new(&scene).with_context(|| format!("scene file {}", a.input.scene.display()))?);
    let tether = TetherState::from_path(space.clone(), &path)
        .with_context(|| format!("path file {}", a.input.path.display()))?;
    let taut = tether.taut();
    let winding = winding_vector(&path, space.centers());
    let taut_winding = winding_vector(&taut, space.centers());
    let max_abs_winding = max_abs(&taut_winding);
    let out = json!({
        "winding": winding,
        "taut": taut.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
        "taut_length": polyline_length(&taut),
        "taut_winding": taut_winding,
        "max_abs_winding": max_abs_winding,
        "tangled": is_tangled(&taut_winding, a.threshold),
        "energy": Barrier::default().energy(&winding),
        "path_length": polyline_length(&path),
    });
    println!("{out}");
    Ok(())
}
