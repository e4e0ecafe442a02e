//! `tmpd data`: the expert dataset (RRTConnect → B-spline → GPMP), in parallel over contexts,
//! resumable, written atomically as safetensors plus a JSON sidecar.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::json;
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tmpd_expert::{ContextData, ContextGenerator, DataConfig, Dataset, Rejections};
use tmpd_geom::base_map;
use tmpd_io::{Journal, write_bytes_atomic, write_text_atomic};

/// Arguments of `tmpd data`.
#[derive(clap::Args)]
pub struct Args {
    /// Base map to generate on.
    #[arg(long, default_value = "dense2d")]
    map: String,
    /// Number of start/goal contexts.
    #[arg(long, default_value_t = 500)]
    contexts: usize,
    /// Trajectories per context.
    #[arg(long, default_value_t = 20)]
    per_context: usize,
    /// Clearance every trajectory keeps from the obstacles (default 0.05, the benchmark's robot; MPD's is 0.03).
    #[arg(long)]
    robot_radius: Option<f64>,
    /// Seed of the run.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output safetensors file (a `.json` sidecar is written beside it).
    #[arg(long, default_value = "data/dense2d.safetensors")]
    out: PathBuf,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
}

/// The journal of finished contexts, `OUT.partial.jsonl`: a header line naming the run, then one
/// line per context. A run that is interrupted resumes from it; a torn last line is ignored.
fn journal_path(out: &Path) -> PathBuf {
    out.with_extension("partial.jsonl")
}

/// Runs `tmpd data`.
pub fn run(a: Args) -> Result<()> {
    let scene = base_map(&a.map)?;
    let mut cfg = DataConfig { contexts: a.contexts, per_context: a.per_context, ..DataConfig::default() };
    if cfg.contexts == 0 || cfg.per_context == 0 {
        bail!("--contexts and --per-context must be positive");
    }
    if let Some(r) = a.robot_radius {
        if !(r.is_finite() && r >= 0.0) {
            bail!("--robot-radius must be a finite, non-negative number (got {r})");
        }
        cfg.expert.robot_radius = r;
    }
    // Before any file is touched: a radius that leaves the robot no room fails here.
    let generator =
        ContextGenerator::new(&scene, &cfg).with_context(|| format!("cannot generate data on {}", a.map))?;
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let header = json!({"journal": "tmpd data", "map": a.map, "seed": a.seed, "config": cfg});
    let jpath = journal_path(&a.out);
    let (journal, journaled) = Journal::open_json::<ContextData>(&jpath, Some(&header))?;
    let mut done: BTreeMap<usize, ContextData> = journaled.into_iter().map(|c| (c.index, c)).collect();
    let todo: Vec<usize> = (0..cfg.contexts).filter(|i| !done.contains_key(i)).collect();
    if !done.is_empty() {
        eprintln!("resuming: {} of {} contexts already done ({})", done.len(), cfg.contexts, jpath.display());
    }
    let bar = if a.quiet { ProgressBar::hidden() } else { ProgressBar::new(cfg.contexts as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} contexts  {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(done.len() as u64);
    let threads = a.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let t0 = Instant::now();
    let fresh: Result<Vec<ContextData>> = pool.install(|| {
        todo.par_iter()
            .map(|&i| {
                let c = generator.generate(a.seed, i)?;
                journal.append_json(&c)?;
                bar.inc(1);
                Ok(c)
            })
            .collect()
    });
    bar.finish_and_clear();
    let fresh = fresh?;
    let gen_time = t0.elapsed().as_secs_f64();
    for c in fresh {
        done.insert(c.index, c);
    }
    let contexts: Vec<ContextData> = done.into_values().collect();
    let mut rejections = Rejections::default();
    for c in &contexts {
        rejections += c.rejections;
    }
    let dataset = Dataset::from_contexts(cfg.expert.horizon, &contexts);
    // One metadata entry: a HashMap's order is random, and the file must be the same every run.
    let meta = HashMap::from([("tmpd".to_string(), json!({"map": a.map, "seed": a.seed}).to_string())]);
    let bytes = dataset.to_safetensors(meta)?;
    write_bytes_atomic(&a.out, &bytes)?;
    let sidecar = json!({
        "file": a.out.file_name().map(|f| f.to_string_lossy().into_owned()),
        "sha256": format!("{:x}", Sha256::digest(&bytes)),
        "map": a.map,
        "seed": a.seed,
        "contexts": contexts.len(),
        "per_context": cfg.per_context,
        "trajectories": dataset.len(),
        "horizon": cfg.expert.horizon,
        "tensors": {"trajectories": [dataset.len(), cfg.expert.horizon, 2], "start": [dataset.len(), 2], "goal": [dataset.len(), 2], "context": [dataset.len()]},
        "rejections": rejections,
        "threads": threads,
        "time_s": gen_time,
        "config": cfg,
        "tmpd_version": env!("CARGO_PKG_VERSION"),
        "command": std::env::args().collect::<Vec<_>>().join(" "),
    });
    write_text_atomic(&a.out.with_extension("json"), &(serde_json::to_string_pretty(&sidecar)? + "\n"))?;
    drop(journal);
    std::fs::remove_file(&jpath).ok();
    println!(
        "{} trajectories ({} contexts) in {:.1} s on {} threads; rejected: {} without an RRT path, {} in collision, {} pairs replaced -> {}",
        dataset.len(),
        contexts.len(),
        gen_time,
        threads,
        rejections.no_rrt_path,
        rejections.collision,
        rejections.replaced_pairs,
        a.out.display()
    );
    Ok(())
}
