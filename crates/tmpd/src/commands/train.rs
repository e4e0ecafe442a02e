//! `tmpd train`: trains the diffusion model on an expert dataset, with a progress bar, a CSV log,
//! atomic checkpoints that survive `kill -9` (rerun the same command to resume), and early stopping.
//! The best EMA weights (by validation loss) are kept as `DIR/model.safetensors` + `DIR/model.json`.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tmpd_diffusion::train::{TrainConfig, TrainState, Trainer, prepare};
use tmpd_diffusion::{ModelConfig, ScheduleConfig, UnetConfig};
use tmpd_expert::Dataset;
use tmpd_io::{write_atomic, write_text_atomic};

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
        Err(_) => Ok(None),
    }
}

/// The weights and config of `--init` (the config is the `.json` beside the weights).
fn read_init(path: &Path) -> Result<(Vec<u8>, ModelConfig)> {
    let (weights, text) = crate::model::read_files(path)?;
    let cfg: ModelConfig = serde_json::from_str(&text)
        .with_context(|| format!("invalid model config {}", path.with_extension("json").display()))?;
    Ok((weights, cfg))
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
        Some((p, _, c)) if c.unet.horizon != dataset.horizon => bail!(
            "{} has horizon {} but the dataset {} has {}",
            p.display(),
            c.unet.horizon,
            a.data.display(),
            dataset.horizon
        ),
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
    let mut trainer = Trainer::new(&unet, &cfg, data)?;
    if let Some((path, weights, _)) = &init {
        trainer.init_from(weights).with_context(|| format!("model {} does not fit the network", path.display()))?;
    }
    let mut elapsed_before = 0.0;
    if let Some(ck) = read_checkpoint(&a.out)? {
        if ck.data_sha256 != data_sha || ck.config.seed != cfg.seed || ck.config.batch != cfg.batch {
            bail!("{} holds a run on other data or parameters; use another --out", a.out.display());
        }
        let blob = std::fs::read(a.out.join(&ck.file)).with_context(|| format!("missing checkpoint {}", ck.file))?;
        trainer.restore(&blob, &ck.state)?;
        elapsed_before = ck.elapsed_s;
        eprintln!("resuming at step {} ({})", ck.state.step, a.out.join(&ck.file).display());
    }
    let log_path = a.out.join("log.csv");
    if !log_path.exists() {
        write_text_atomic(&log_path, "step,train_loss,val_loss,elapsed_s\n")?;
    }
    let mut log = std::fs::OpenOptions::new().append(true).open(&log_path)?;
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
            writeln!(log, "{},{train_loss},{val},{elapsed:.1}", trainer.step)?;
            log.flush()?;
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
                write_atomic(&a.out.join("model.safetensors"), |p| std::fs::write(p, &weights).map_err(Into::into))?;
                write_text_atomic(&a.out.join("model.json"), &(serde_json::to_string_pretty(&model)? + "\n"))?;
            }
            // The checkpoint file is named by its step and written before the JSON that points at it.
            let file = format!("checkpoint-{}.safetensors", trainer.step);
            let blob = trainer.checkpoint_safetensors()?;
            write_atomic(&a.out.join(&file), |p| std::fs::write(p, &blob).map_err(Into::into))?;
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
