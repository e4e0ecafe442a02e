//! `tmpd demo`: the quick-start job — one lifelong tethered-navigation trial with TMPD on the
//! shipped model: a random benchmark scene, an anchor and five goals; every step is planned
//! from the current position with the tether so far, executed, and the tether updated. Prints a
//! step-by-step summary and writes a picture.

use anyhow::Result;
use std::path::PathBuf;
use tmpd_bench::render::{Layer, Panel, render_panels};
use tmpd_bench::{LifelongConfig, PlannerKind, lifelong};
use tmpd_diffusion::TmpdPlanner;
use tmpd_geom::{path_to_json_string, polyline_length};
use tmpd_io::write_text_atomic;

/// Arguments of `tmpd demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Seed of the scene, the trial and the sampling.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Picture to write (.svg or .png).
    #[arg(long, default_value = "demo.svg")]
    out: PathBuf,
    /// Also write the executed path as Path JSON.
    #[arg(long)]
    path_out: Option<PathBuf>,
    /// Diffusion model (`model.safetensors` with `model.json` beside it); default: the shipped one.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Run the network on the fast convolutions (Winograd + direct SIMD kernels): faster, its
    /// results differ from the default's at the float level.
    #[arg(long)]
    fast_kernels: bool,
}

/// Runs `tmpd demo`.
pub fn run(a: Args) -> Result<()> {
    let cfg = LifelongConfig::default();
    let mut planner = TmpdPlanner::new(crate::model::load(a.model.as_deref(), a.fast_kernels)?);
    let (scene, anchor, goals) = lifelong::make_trial(&cfg, a.seed, 0)?;
    println!(
        "scene: {} random ({} obstacles), anchor ({:.3}, {:.3}), {} goals; planner: TMPD ({} samples)",
        cfg.map,
        scene.obstacles.len(),
        anchor.x,
        anchor.y,
        goals.len(),
        planner.cfg.sampler.samples
    );
    // Per step: (samples, collision-free, classes, classes evaluated) of the back-end.
    let mut pools: Vec<(usize, usize, usize, usize)> = Vec::new();
    let (mut last_pool, mut last_step) = (Vec::new(), None);
    let rec = lifelong::run_trial(&cfg, a.seed, 0, PlannerKind::Tmpd, &mut planner, &mut |k, p: &TmpdPlanner, _| {
        if let Some(d) = &p.last {
            pools.push((d.samples.len(), d.free.len(), d.selection.classes.len(), d.selection.evaluated));
            last_pool.clone_from(&d.samples);
            last_step = Some(k + 1);
        }
    })?;
    println!("step  goal               time_s  free/samples  classes  evaluated  length  max|W|  tether");
    for (k, s) in rec.steps.iter().enumerate() {
        let goal = goals[k];
        match (&s.error, pools.get(k)) {
            (None, Some(&(n, free, classes, evaluated))) => println!(
                "{:>4}  ({:>6.3}, {:>6.3})  {:>7.2}  {:>12}  {:>7}  {:>9}  {:>6.3}  {:>6.3}  {}",
                k + 1,
                goal.x,
                goal.y,
                s.time_s,
                format!("{free}/{n}"),
                classes,
                evaluated,
                polyline_length(&lifelong::points(&s.path)),
                s.max_abs_winding,
                if s.tangle_free { "tangle-free" } else { "TANGLED" }
            ),
            (e, _) => println!(
                "{:>4}  ({:>6.3}, {:>6.3})  {:>7.2}  failed: {}",
                k + 1,
                goal.x,
                goal.y,
                s.time_s,
                e.as_deref().unwrap_or("no plan")
            ),
        }
    }
    let (history, taut) = lifelong::replay(&scene, &rec)?;
    let verdict = if rec.tangle_free {
        "every goal reached, tether never tangled"
    } else if rec.reach {
        "every goal reached, but the tether tangled"
    } else {
        "a goal was not reached"
    };
    println!("trial: {verdict}; taut tether {:.3} long, J_topo {:.3}", polyline_length(&taut), rec.topo_energy);
    let samples = match last_step {
        Some(k) if k == goals.len() => "the last step's samples".to_string(),
        Some(k) => format!("step {k}'s samples (the last planned)"),
        None => "no step planned".to_string(),
    };
    let panel = Panel {
        title: format!("TMPD demo, seed {}: {verdict}", a.seed),
        scene: &scene,
        layers: vec![
            Layer::Candidates { paths: last_pool }.named(samples),
            Layer::Path { points: history.clone(), color: 0 }.named("executed path"),
            Layer::Taut { points: taut }.named("taut tether"),
            Layer::Anchor { at: anchor }.named("anchor (tether fixed here)"),
            Layer::Goals { points: goals.clone() }.named("goals, in visiting order"),
        ],
    };
    render_panels(&[panel], &a.out)?;
    if let Some(p) = &a.path_out {
        write_text_atomic(p, &path_to_json_string(&history))?;
    }
    println!("picture: {}", a.out.display());
    Ok(())
}
