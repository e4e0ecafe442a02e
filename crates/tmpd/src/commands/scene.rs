//! `tmpd scene`: a random benchmark scene.

use anyhow::Result;
use std::path::PathBuf;
use tmpd_geom::{SceneGenConfig, base_map, random_scene};
use tmpd_io::write_text_atomic;

/// Arguments of `tmpd scene`.
#[derive(clap::Args)]
pub struct Args {
    /// Seed of the scene.
    #[arg(long)]
    seed: u64,
    /// Base map (dense2d, simple2d, narrow_passage_dense2d).
    #[arg(long, default_value = "dense2d")]
    map: String,
    /// Write the scene here instead of printing it.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Runs `tmpd scene`.
pub fn run(a: Args) -> Result<()> {
    let scene = random_scene(&base_map(&a.map)?, &SceneGenConfig::default(), a.seed);
    let text = scene.to_json_string() + "\n";
    match a.out {
        Some(path) => Ok(write_text_atomic(&path, &text)?),
        None => {
            print!("{text}");
            Ok(())
        }
    }
}
