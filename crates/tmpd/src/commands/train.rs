//! `tmpd train`: trains the diffusion model on an expert dataset, with a progress bar, a CSV log,
//! atomic checkpoints that survive `kill -9` (rerun the same command to resume), and early stopping.
//! The best EMA weights (by validation loss) are kept as `DIR/model.safetensors` + `DIR/model.json`.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tmpd_diffusion::train::{TrainConfig, TrainState, Trainer, prepare};
use tmpd_diffusion::{DiffusionModel, ModelConfig, ScheduleConfig, UnetConfig};
use tmpd_expert::Dataset;
use tmpd_io::{Journal, write_bytes_atomic, write_text_atomic};

/// The header of `DIR/log.csv`, one row per validation.
const LOG_HEADER: &str = "step,train_loss,val_loss,elapsed_s";

/// Arguments of `tmpd train`.
#[derive(clap::Args)]
pub struct Args {
    /// Expert dataset (safetensors from `tmpd data`).
    #[arg(long)]
    data: PathBuf,
    /// Output folder (model, checkpoints, log).
    #[arg(long)]
    out: PathBuf,
    /// Maximum optimisation steps.
    #[arg(long, default_value_t = 20_000)]
    steps: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Steps between validations and checkpoints.
    #[arg(long, default_value_t = 250)]
    eval_every: usize,
    /// Batch size.
    #[arg(long, default_value_t = 128)]
    batch: usize,
    /// Start from this trained model (`model.safetensors`, its `.json` beside it) instead of
    /// fresh weights: fine-tuning on new data keeps that model's normalisation.
    #[arg(long)]
    init: Option<PathBuf>,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Checkpoint {
    state: TrainState,
    file: String,
    data_sha256: String,
    config: TrainConfig,
    elapsed_s: f64,
}

fn read_checkpoint(dir: &Path) -> Result<Option<Checkpoint>> {
    let p = dir.join("checkpoint.json");
    match std::fs::read_to_string(&p) {
        Ok(t) => Ok(Some(serde_json::from_str(&t).with_context(|| format!("corrupt {}", p.display()))?)),
        // No checkpoint: a fresh run. Any other failure must not silently restart training.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("cannot read {}", p.display())),
    }
}

/// The weights and config of `--init` (the config is the `.json` beside the weights), loaded as
/// a model so that they are checked against each other before a network is built from them.
fn read_init(path: &Path) -> Result<(Vec<u8>, ModelConfig)> {
    let (weights, text) = crate::model::read_files(path)?;
    let model =
        DiffusionModel::from_bytes(&weights, &text).with_context(|| format!("invalid model {}", path.display()))?;
    Ok((weights, model.config))
}

/// The step of a `log.csv` row (its first field).
fn log_step(row: &str) -> Option<usize> {
    row.split(',').next()?.parse().ok()
}

/// Runs `tmpd train`.
pub fn run(a: Args) -> Result<()> {
    let bytes = std::fs::read(&a.data).with_context(|| format!("cannot read dataset {}", a.data.display()))?;
    let data_sha = format!("{:x}", Sha256::digest(&bytes));
    let dataset = Dataset::from_safetensors(&bytes).with_context(|| format!("invalid dataset {}", a.data.display()))?;
    if dataset.len() < 2 {
        bail!("dataset {} has too few trajectories", a.data.display());
    }
    if a.batch == 0 || a.eval_every == 0 {
        bail!("--batch and --eval-every must be positive");
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let init = a.init.as_deref().map(|p| read_init(p).map(|(w, c)| (p, w, c))).transpose()?;
    let (data, norm) = prepare(&dataset, init.as_ref().map(|(_, _, c)| c.normalizer));
    let unet = match &init {
        Some((_, _, c)) => c.unet.clone(),
        None => UnetConfig { horizon: dataset.horizon, ..UnetConfig::default() },
    };
    let cfg = TrainConfig {
        steps: a.steps,
        batch: a.batch,
        eval_every: a.eval_every,
        seed: a.seed,
        ..TrainConfig::default()
    };
    let network = init.as_ref().map_or("a fresh network".to_string(), |(p, _, _)| format!("the model {}", p.display()));
    let mut trainer = Trainer::new(&unet, &cfg, data)
        .with_context(|| format!("cannot train {network} on the dataset {}", a.data.display()))?;
    if let Some((path, weights, _)) = &init {
        trainer.init_from(weights).with_context(|| format!("model {} does not fit the network", path.display()))?;
    }
    let mut elapsed_before = 0.0;
    if let Some(ck) = read_checkpoint(&a.out)? {
        if ck.data_sha256 != data_sha || ck.config.seed != cfg.seed || ck.config.batch != cfg.batch {
            bail!("{} holds a run on other data or parameters; use another --out", a.out.display());
        }
        let path = a.out.join(&ck.file);
        let blob = std::fs::read(&path).with_context(|| format!("missing checkpoint {}", path.display()))?;
        trainer.restore(&blob, &ck.state).with_context(|| format!("corrupt checkpoint {}", path.display()))?;
        elapsed_before = ck.elapsed_s;
        eprintln!("resuming at step {} ({})", ck.state.step, path.display());
    }
    // Rows after the checkpoint's step come from steps the resumed run repeats: dropped, so that
    // each step is logged once.
    let resumed_at = trainer.step;
    let (log, _) =
        Journal::open(&a.out.join("log.csv"), Some(LOG_HEADER), |row| log_step(row).is_some_and(|s| s <= resumed_at))?;
    let bar = if a.quiet { ProgressBar::hidden() } else { ProgressBar::new(cfg.steps as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {msg}  {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(trainer.step as u64);
    let (train_n, val_n) = trainer.split_sizes();
    let t0 = Instant::now();
    let mut window = Vec::new();
    while !trainer.should_stop() {
        let loss = trainer.train_step()?;
        window.push(loss);
        bar.inc(1);
        if trainer.step % cfg.eval_every == 0 || trainer.step >= cfg.steps {
            let val = trainer.validate()?;
            let train_loss = window.iter().sum::<f32>() / window.len().max(1) as f32;
            window.clear();
            let elapsed = elapsed_before + t0.elapsed().as_secs_f64();
            log.append(&format!("{},{train_loss},{val},{elapsed:.1}", trainer.step))?;
            bar.set_message(format!("train {train_loss:.4}  val {val:.4}"));
            if trainer.record_validation(val) {
                let record = json!({
                    "steps": trainer.step, "train_loss": train_loss, "val_loss": val, "wall_time_s": elapsed,
                    "train_trajectories": train_n, "val_trajectories": val_n, "data": a.data.display().to_string(),
                    "data_sha256": data_sha, "config": cfg,
                    "init": a.init.as_ref().map(|p| p.display().to_string()),
                });
                let model = ModelConfig {
                    unet: unet.clone(),
                    schedule: ScheduleConfig::default(),
                    normalizer: norm,
                    training: record,
                };
                let weights = trainer.ema_safetensors()?;
                write_bytes_atomic(&a.out.join("model.safetensors"), &weights)?;
                write_text_atomic(&a.out.join("model.json"), &(serde_json::to_string_pretty(&model)? + "\n"))?;
            }
            // The checkpoint file is named by its step and written before the JSON that points at it.
            let file = format!("checkpoint-{}.safetensors", trainer.step);
            let blob = trainer.checkpoint_safetensors()?;
            write_bytes_atomic(&a.out.join(&file), &blob)?;
            let previous = read_checkpoint(&a.out)?.map(|c| c.file);
            let ck = Checkpoint {
                state: trainer.state(),
                file: file.clone(),
                data_sha256: data_sha.clone(),
                config: cfg.clone(),
                elapsed_s: elapsed,
            };
            write_text_atomic(&a.out.join("checkpoint.json"), &serde_json::to_string_pretty(&ck)?)?;
            if let Some(old) = previous.filter(|o| *o != file) {
                let _ = std::fs::remove_file(a.out.join(old));
            }
        }
    }
    bar.finish_and_clear();
    let best = trainer.best.map_or("none".to_string(), |(v, s)| format!("{v:.5} at step {s}"));
    println!(
        "stopped at step {}; best validation loss {best}; model in {}",
        trainer.step,
        a.out.join("model.safetensors").display()
    );
    Ok(())
}
