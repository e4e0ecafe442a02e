//! `tmpd tether-sim`: drag a simulated cable along an executed path and check it against the
//! planner's tether model (the paper's Unity/AGX validation, open).

use anyhow::{Context, Result};
use serde_json::json;
use std::path::PathBuf;
use tmpd_bench::render::{Layer, Panel, render_animation};
use tmpd_tether::{CableConfig, simulate};

/// Arguments of `tmpd tether-sim`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: super::SceneAndPath,
    /// Animation of the cable: `.gif`, or `.svg` / `.png` for a strip of frames.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Cable parameters, a JSON file of `CableConfig` fields (the others keep their defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Robot speed along the path (m/s); overrides the config.
    #[arg(long)]
    speed: Option<f64>,
    /// Number of cable particles; overrides the config.
    #[arg(long)]
    particles: Option<usize>,
    /// Coulomb friction μ at the contacts (overrides the config's `friction`; at least 8
    /// constraint passes then): the output adds `"capstan_ratio"` (e^{μθ} of the taut tether)
    /// beside `"tension_ratio"` (simulated T_robot / T_base at the end of the motion).
    #[arg(long)]
    mu: Option<f64>,
}

/// Frames per simulated second in the animation, and the most frames it keeps.
const FPS: f64 = 10.0;
const MAX_FRAMES: usize = 150;

/// Runs `tmpd tether-sim`.
pub fn run(a: Args) -> Result<()> {
    let (scene, path) = a.input.read()?;
    let mut cfg: CableConfig = match &a.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("cannot read config file {}", p.display()))?;
            serde_json::from_str(&text).with_context(|| format!("config file {}", p.display()))?
        }
        None => CableConfig::default(),
    };
    if let Some(s) = a.speed {
        cfg.speed = s;
    }
    if let Some(n) = a.particles {
        cfg.particles = n;
    }
    if let Some(mu) = a.mu {
        cfg = cfg.with_friction(mu);
    }
    cfg.validate().context("cable configuration")?;
    let mut frames: Vec<(f64, Vec<tmpd_geom::Vec2>)> = Vec::new();
    let mut record = |c: &tmpd_tether::Cable| {
        if a.out.is_some() && frames.last().is_none_or(|(t, _)| c.time() >= t + 1.0 / FPS) {
            frames.push((c.time(), c.points().to_vec()));
        }
    };
    let t0 = std::time::Instant::now();
    let reports = simulate(&scene, &path, &[], &cfg, &mut record)
        .with_context(|| format!("simulating the cable along {}", a.input.path.display()))?;
    let wall = t0.elapsed().as_secs_f64();
    let r = reports.last().context("no simulated step")?;
    if let Some(out) = &a.out {
        let space = std::sync::Arc::new(tmpd_topo::FreeSpace::new(&scene)?);
        let taut = tmpd_topo::taut_tether(space, &path)?;
        let picked: Vec<usize> = if frames.len() <= MAX_FRAMES {
            (0..frames.len()).collect()
        } else {
            (0..MAX_FRAMES).map(|k| k * (frames.len() - 1) / (MAX_FRAMES - 1)).collect()
        };
        let mut panels: Vec<Panel> = picked
            .into_iter()
            .map(|i| Panel {
                title: format!("t = {:.1} s", frames[i].0),
                scene: &scene,
                layers: vec![
                    Layer::Path { points: path.clone(), color: 0 },
                    Layer::Cable { points: frames[i].1.clone() },
                ],
            })
            .collect();
        let settled: Vec<tmpd_geom::Vec2> = r.cable.iter().map(|&[x, y]| tmpd_geom::Vec2::new(x, y)).collect();
        panels.push(Panel {
            title: format!("settled, t = {:.1} s (red: taut tether)", r.sim_time_s),
            scene: &scene,
            layers: vec![
                Layer::Path { points: path.clone(), color: 0 },
                Layer::Taut { points: taut },
                Layer::Cable { points: settled },
            ],
        });
        render_animation(&panels, out, (1000.0 / FPS) as u32)?;
        eprintln!("animation: {}", out.display());
    }
    let mut out = json!({
        "agrees": r.agrees,
        "hausdorff": r.hausdorff,
        "steps": r.steps,
        "sim_time_s": r.sim_time_s,
        "wall_time_s": wall,
        "settled": r.settled,
        "cable_length": r.cable_length,
        "taut_length": r.taut_length,
        "min_clearance": r.min_clearance,
        "length_limited": r.length_limited,
        // The motion and settle against their wall time (the pull test's is apart).
        "real_time_factor": r.sim_time_s / r.wall_time_s.max(1e-9),
        "particles": cfg.particles,
        "cable": r.cable,
        "tension_ratio": r.tension_ratio,
        "friction": cfg.friction,
    });
    if let Some(c) = r.capstan_ratio {
        out["capstan_ratio"] = json!(c);
    }
    if let Some(t) = r.pull_wall_time_s {
        out["pull_wall_time_s"] = json!(t);
    }
    println!("{out}");
    Ok(())
}
