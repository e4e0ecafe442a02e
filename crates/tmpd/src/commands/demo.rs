//! `tmpd demo`: the quick-start job. Until the planners and the diffusion model land, it shows
//! the tether model end to end: a random benchmark scene, a tethered robot wandering from its
//! anchor, and the taut tether and tangle verdict after every leg, with a picture.

use crate::io::write_text_atomic;
use crate::render::{Layer, render_to_file};
use anyhow::Result;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::sync::Arc;
use tmpd_geom::{
    SceneGenConfig, TrialConfig, base_map, path_to_json_string, polyline_length, random_scene, random_walk,
    sample_trial,
};
use tmpd_topo::{DEFAULT_THRESHOLD, FreeSpace, TetherState};

/// Arguments of `tmpd demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Seed of the scene and the motion.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of legs of 60 steps each.
    #[arg(long, default_value_t = 5)]
    legs: usize,
    /// Picture to write (.svg or .png).
    #[arg(long, default_value = "demo.svg")]
    out: PathBuf,
    /// Also write the executed path as Path JSON.
    #[arg(long)]
    path_out: Option<PathBuf>,
}

/// Runs `tmpd demo`.
pub fn run(a: Args) -> Result<()> {
    let scene = random_scene(&base_map("dense2d")?, &SceneGenConfig::default(), a.seed);
    let trial = sample_trial(&scene, &TrialConfig::default(), a.seed)?;
    let space = Arc::new(FreeSpace::new(&scene)?);
    let mut tether = TetherState::new(space, trial.anchor)?;
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    println!(
        "scene: dense2d random #{} ({} obstacles), anchor ({:.3}, {:.3})",
        a.seed,
        scene.obstacles.len(),
        trial.anchor.x,
        trial.anchor.y
    );
    println!("leg  path_len  taut_len  max|W|  tangled");
    for leg in 1..=a.legs {
        let walk = random_walk(&scene, &mut rng, tether.end(), 60, 0.04, 0.05);
        tether.extend(&walk)?;
        let taut = tether.taut();
        println!(
            "{leg:>3}  {:>8.3}  {:>8.3}  {:>6.3}  {}",
            polyline_length(tether.history()),
            polyline_length(&taut),
            tether.max_abs_winding(),
            tether.is_tangled(DEFAULT_THRESHOLD)
        );
    }
    let layers = [Layer::Path { points: tether.history().to_vec(), color: 0 }, Layer::Taut { points: tether.taut() }];
    render_to_file(&scene, &layers, &a.out)?;
    if let Some(p) = &a.path_out {
        write_text_atomic(p, &path_to_json_string(tether.history()))?;
    }
    println!("picture: {} (blue: executed path, red: taut tether)", a.out.display());
    Ok(())
}
