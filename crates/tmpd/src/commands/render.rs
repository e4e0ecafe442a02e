//! `tmpd render`: a picture of a scene, paths and their taut tethers.

use anyhow::{Context, Result};
use std::path::PathBuf;
use std::sync::Arc;
use tmpd_bench::render::{Layer, render_to_file};
use tmpd_io::{read_path, read_scene};
use tmpd_topo::{FreeSpace, PATH_TOLERANCE, taut_tether};

/// Arguments of `tmpd render`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene JSON file.
    #[arg(long)]
    scene: PathBuf,
    /// Path JSON files to draw (repeatable).
    #[arg(long)]
    path: Vec<PathBuf>,
    /// Also draw each path's taut tether.
    #[arg(long)]
    taut: bool,
    /// Output picture (.svg or .png).
    #[arg(long, default_value = "scene.svg")]
    out: PathBuf,
}

/// Runs `tmpd render`.
pub fn run(a: Args) -> Result<()> {
    let scene = read_scene(&a.scene)?;
    let space = if a.taut { Some(Arc::new(FreeSpace::new(&scene)?)) } else { None };
    let mut layers = Vec::new();
    for (i, file) in a.path.iter().enumerate() {
        let points = read_path(file)?;
        if let Some(space) = &space {
            // A taut tether needs a collision-free path; a plain drawing shows colliding ones too.
            scene.check_path(&points, 0.0, PATH_TOLERANCE).with_context(|| format!("path file {}", file.display()))?;
            let taut = taut_tether(space.clone(), &points).with_context(|| format!("path file {}", file.display()))?;
            layers.push(Layer::Path { points, color: i });
            layers.push(Layer::Taut { points: taut });
        } else {
            layers.push(Layer::Path { points, color: i });
        }
    }
    Ok(render_to_file(&scene, layers, &a.out)?)
}
