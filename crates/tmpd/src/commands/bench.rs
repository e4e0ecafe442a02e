//! `tmpd bench`: the paper's three tables, regenerated.
//!
//! - `lifelong`: Table II (and Fig. 4, Fig. 5): lifelong tethered navigation, any planners.
//! - `single`: Table I: MPD vs TMPD on tether-free point-to-point queries.
//! - `ablation`: Table III: TMPD with one sampler setting swept at a time.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use tmpd_bench::{LifelongConfig, PlannerKind, RunSpec, figures, report, runner};
use tmpd_diffusion::SamplerConfig;
use tmpd_io::write_text_atomic;

/// Arguments of `tmpd bench`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    which: Which,
}

#[derive(clap::Subcommand)]
enum Which {
    /// Lifelong tethered navigation (Table II): results.json, table.md, trials.jsonl, figures.
    Lifelong(Common),
    /// Tether-free point-to-point queries (Table I).
    Single(Common),
    /// TMPD's sampler settings swept one at a time (Table III).
    Ablation(Ablation),
    /// Merges the shards of a run (`--shard I/N` folders) into OUT: the same trials.jsonl,
    /// results.json, table.md and figures as the unsharded run (timings aside).
    Merge {
        /// The merged run's folder.
        out: PathBuf,
        /// The shards' folders (every shard 0..N once).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Diffusion model for Fig. 4 (default: the shipped one).
        #[arg(long)]
        model: Option<PathBuf>,
        /// Skip the figures.
        #[arg(long)]
        no_figures: bool,
    },
    /// Writes DIR/index.html: one self-contained page of the run (tables; per trial and planner
    /// the scene, each step's path, the taut tether after it, |W| per obstacle, the verdicts;
    /// a step slider and a filter for failed steps).
    View {
        /// The run's folder.
        dir: PathBuf,
    },
    /// Writes an existing run (`DIR/config.json`, `DIR/trials.jsonl`) as an OMPL benchmark log,
    /// for `ompl_benchmark_statistics` and Planner Arena.
    ExportOmpl {
        /// The run's folder.
        dir: PathBuf,
        /// The log to write.
        file: PathBuf,
    },
}

#[derive(clap::Args)]
struct Common {
    /// Planners, comma-separated (topo-astar, topo-rrt, mpd, tmpd, rrt-connect).
    #[arg(long)]
    planners: Option<String>,
    /// Number of trials.
    #[arg(long, default_value_t = 100)]
    trials: usize,
    /// Seed of scenes, trials and planners.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder (an interrupted run resumes from its trials.jsonl).
    #[arg(long)]
    out: PathBuf,
    /// Diffusion model (`model.safetensors` with `model.json` beside it); default: the shipped one.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Run the diffusion planners' network on the fast convolutions (Winograd + direct SIMD
    /// kernels; recorded in config.json as `fast_kernels`): faster, results that differ from the
    /// default's at the float level.
    #[arg(long)]
    fast_kernels: bool,
    /// Trials run at once (default: classical planners on all cores, diffusion planners one at a
    /// time, each using all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Skip the figures.
    #[arg(long)]
    no_figures: bool,
    #[command(flatten)]
    vetoes: super::VetoArgs,
    /// Tether length budget given to every tethered planner; each step is also judged on it
    /// (`within_tether_length`). Default: none (the paper's).
    #[arg(long)]
    tether_length: Option<f64>,
    /// TMPD's candidate source: `diffusion` (the paper's) or `diffusion+topo-vg`.
    #[arg(long, default_value = "diffusion")]
    candidates: tmpd_diffusion::Candidates,
    /// Run only the trials with index ≡ I (mod N), into its own --out (resumable); `tmpd bench
    /// merge` puts the N shards back together.
    #[arg(long)]
    shard: Option<tmpd_bench::Shard>,
    /// Also write the run as an OMPL benchmark log (one run per planning step) to this file.
    #[arg(long)]
    ompl_log: Option<PathBuf>,
    /// Also drag a simulated cable along every trial's executed steps and report how often it
    /// settles in the tether model's homotopy class (`tether.jsonl`, `results.json` "tether_sim").
    #[arg(long)]
    simulate_tether: bool,
    /// Settings of one planner, `PLANNER=JSON`, merged into its defaults by field like `tmpd plan
    /// --config` (repeatable), e.g. `tmpd='{"sampler":{"denoise_steps":6}}'`. Recorded in
    /// `config.json` → `settings`.
    #[arg(long = "config", value_name = "PLANNER=JSON")]
    config: Vec<String>,
}

#[derive(clap::Args)]
struct Ablation {
    #[command(flatten)]
    common: Common,
    /// A sweep `FIELD=v1,v2,...` over a `SamplerConfig` field of TMPD (repeatable); default: the
    /// paper's four (noise_scale, samples, guide_fraction, guide_steps) and ours (denoise_steps,
    /// retries, first_unwind).
    #[arg(long)]
    sweep: Vec<String>,
}

/// Runs `tmpd bench`.
pub fn run(a: Args) -> Result<()> {
    match a.which {
        Which::Lifelong(c) => lifelong(&c, &PlannerKind::TABLE_II, LifelongConfig::default()),
        Which::Single(c) => {
            let mut cfg = LifelongConfig::default();
            cfg.trial.waypoints = 1;
            cfg.scenes = 1;
            lifelong(&c, &PlannerKind::TABLE_I, cfg)
        }
        Which::Ablation(a) => ablation(&a),
        Which::ExportOmpl { dir, file } => export_ompl(&dir, &file),
        Which::View { dir } => {
            let page = tmpd_bench::view::write_view(&dir)?;
            let size = std::fs::metadata(&page).map_or(0, |m| m.len());
            println!("results page: {} ({:.1} MB)", page.display(), size as f64 / 1e6);
            Ok(())
        }
        Which::Merge { out, dirs, model, no_figures } => merge(&out, &dirs, model.as_deref(), no_figures),
    }
}

/// `tmpd bench merge OUT DIR...`.
fn merge(out: &Path, dirs: &[PathBuf], model: Option<&Path>, no_figures: bool) -> Result<()> {
    let records = runner::merge(out, dirs)?;
    print!("{}", std::fs::read_to_string(out.join("table.md"))?);
    if !no_figures {
        let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("config.json"))?)?;
        let planners: Vec<PlannerKind> = serde_json::from_value(config["planners"].clone())?;
        let model =
            if planners.iter().any(|k| k.uses_model()) { Some(crate::model::load(model, false)?) } else { None };
        let spec = RunSpec {
            cfg: serde_json::from_value(config["lifelong"].clone())?,
            seed: config["seed"].as_u64().unwrap_or(0),
            trials: config["trials"].as_u64().unwrap_or(0) as usize,
            planners,
            model,
            sampler: serde_json::from_value(config["sampler"].clone())?,
            settings: Vec::new(),
            jobs: None,
            veto: Default::default(),
            vetoes: Default::default(),
            candidates: Default::default(),
            shard: None,
        };
        draw_figures(&spec, &records, out);
    }
    println!("merged {} shards: {}", dirs.len(), out.join("results.json").display());
    Ok(())
}

/// `tmpd bench export-ompl DIR FILE`.
fn export_ompl(dir: &Path, file: &Path) -> Result<()> {
    let config_path = dir.join("config.json");
    let config: serde_json::Value = serde_json::from_str(&tmpd_io::read_text("run config", &config_path)?)
        .with_context(|| format!("invalid {}", config_path.display()))?;
    let records = runner::read_trials(&dir.join("trials.jsonl"))?;
    // The run started about when it wrote its config.
    let mut at = tmpd_bench::ompl::Provenance::here();
    if let Ok(t) = std::fs::metadata(&config_path).and_then(|m| m.modified()) {
        at.started = t.duration_since(std::time::UNIX_EPOCH).map_or(at.started, |d| d.as_secs());
    }
    write_ompl(dir, &config, &records, file, &at)
}

/// Writes `records` of the run in `dir` as an OMPL log at `file`.
fn write_ompl(
    dir: &Path,
    config: &serde_json::Value,
    records: &[tmpd_bench::TrialRecord],
    file: &Path,
    at: &tmpd_bench::ompl::Provenance,
) -> Result<()> {
    let name = format!("tmpd-{}", dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default());
    let text = tmpd_bench::ompl::log(&name, config, records, at)?;
    write_text_atomic(file, &text)?;
    let steps: usize = records.iter().map(|r| r.steps.len()).sum();
    println!("OMPL log: {} ({steps} runs)", file.display());
    Ok(())
}

fn progress_bar(label: &str) -> ProgressBar {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} trials, {elapsed} elapsed, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(label.to_string());
    bar
}

fn spec(
    c: &Common,
    default_planners: &[PlannerKind],
    cfg: LifelongConfig,
    sampler: Option<SamplerConfig>,
) -> Result<RunSpec> {
    if c.trials == 0 {
        bail!("--trials must be at least 1");
    }
    if c.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    let planners = match c.planners.as_deref() {
        Some(list) => PlannerKind::parse_list(list)?,
        None => default_planners.to_vec(),
    };
    let model = if planners.iter().any(|k| k.uses_model()) {
        Some(crate::model::load(c.model.as_deref(), c.fast_kernels)?)
    } else {
        None
    };
    if c.tether_length.is_some_and(|l| !(l > 0.0 && l.is_finite())) {
        bail!("--tether-length must be a positive number");
    }
    let (mode, kind, capstan) = c.vetoes.parse()?;
    let mut cfg = cfg;
    cfg.tether_length = c.tether_length;
    cfg.capstan = capstan;
    let mut settings = Vec::new();
    for item in &c.config {
        let (name, json) = item.split_once('=').with_context(|| format!("--config '{item}': expected PLANNER=JSON"))?;
        let k: PlannerKind = name.trim().parse()?;
        if !planners.contains(&k) {
            bail!("--config {k}: the run has no planner '{k}' (--planners)");
        }
        let v: serde_json::Value =
            serde_json::from_str(json).with_context(|| format!("--config {k}: '{json}' is not JSON"))?;
        if !v.is_object() {
            bail!("--config {k}: expected a JSON object of settings, got {v}");
        }
        settings.push((k, v));
    }
    let spec = RunSpec {
        cfg,
        seed: c.seed,
        trials: c.trials,
        planners,
        model,
        sampler,
        settings,
        jobs: c.jobs,
        veto: mode.unwrap_or_default(),
        vetoes: kind.unwrap_or_default(),
        candidates: c.candidates,
        shard: c.shard,
    };
    // A bad setting is an error now, not after the first trials.
    for &k in &spec.planners {
        spec.planner(k).with_context(|| format!("--config {k}"))?;
    }
    Ok(spec)
}

fn execute(spec: &RunSpec, dir: &Path, label: &str) -> Result<Vec<tmpd_bench::TrialRecord>> {
    let bar = progress_bar(label);
    let records = runner::run(spec, dir, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    Ok(records)
}

fn lifelong(c: &Common, default_planners: &[PlannerKind], cfg: LifelongConfig) -> Result<()> {
    let spec = spec(c, default_planners, cfg, None)?;
    let records = execute(&spec, &c.out, "trials")?;
    print!("{}", std::fs::read_to_string(c.out.join("table.md"))?);
    if let Some(file) = &c.ompl_log {
        write_ompl(&c.out, &spec.config_json(), &records, file, &tmpd_bench::ompl::Provenance::here())?;
    }
    if c.simulate_tether {
        let bar = progress_bar("cable");
        // With --mu, the cable has that friction too (and the passes friction needs).
        let mut cable = tmpd_tether::CableConfig::default();
        if let Some(mu) = c.vetoes.mu {
            cable = cable.with_friction(mu);
        }
        let summary = tmpd_bench::tether::simulate_run(&records, &cable, &c.out, &|d, t| {
            bar.set_length(t as u64);
            bar.set_position(d as u64);
        })?;
        bar.finish_and_clear();
        println!(
            "\nphysical tether (cable simulation) vs the tether model:\n{}",
            tmpd_bench::tether::table_md(&summary)
        );
    }
    if !c.no_figures {
        draw_figures(&spec, &records, &c.out);
    }
    println!("results: {}", c.out.join("results.json").display());
    Ok(())
}

/// Fig. 5 and (with TMPD) Fig. 4 of a lifelong run, each on a trial that has what it shows. A
/// figure never fails the benchmark, whose results are written by now: one that cannot be drawn
/// is skipped with a warning.
fn draw_figures(spec: &RunSpec, records: &[tmpd_bench::TrialRecord], out: &Path) {
    let fig5 = out.join("planners.svg");
    let drawn = figures::side_by_side_trial(records)
        .context("no trial to show")
        .and_then(|i| Ok(figures::side_by_side(records, i, &fig5).map(|()| i)?));
    report_figure("the planners", &fig5, drawn);
    if let (Some(model), true) = (&spec.model, spec.planners.contains(&PlannerKind::Tmpd)) {
        let fig4 = out.join("candidates.svg");
        let drawn = figures::candidate_pool_trial(records)
            .context("TMPD planned no step of any trial")
            .and_then(|i| Ok(figures::candidate_pool(&spec.cfg, spec.seed, i, model, None, &fig4).map(|()| i)?));
        report_figure("the candidates", &fig4, drawn);
    }
}

fn report_figure(what: &str, path: &Path, drawn: Result<usize>) {
    match drawn {
        Ok(i) => println!("figure: {} (trial {i})", path.display()),
        Err(e) => eprintln!("warning: no figure of {what}: {e:#}"),
    }
}

/// Table III's sweeps: the paper's four, then ours: the few-step sampler's evaluations of the
/// reverse process, the retries (0: our schedule's first batch alone) and the first batch's
/// unwinding samples.
const DEFAULT_SWEEPS: [&str; 7] = [
    "noise_scale=0.5,0.8,1.8,3.0",
    "samples=30,70,100,120",
    "guide_fraction=0.1,0.3,0.7",
    "guide_steps=5,10,15",
    "denoise_steps=4,6,8,10,25",
    "retries=0,8",
    "first_unwind=0,8,16,32",
];

/// `base` with `field` set to `value` (through serde, so any field of the config can be swept).
fn with_field(base: &SamplerConfig, field: &str, value: &str) -> Result<SamplerConfig> {
    let mut v = serde_json::to_value(base)?;
    let slot = v.get_mut(field).with_context(|| format!("--sweep: SamplerConfig has no field '{field}'"))?;
    *slot = serde_json::from_str(value).with_context(|| format!("--sweep {field}: '{value}' is not a JSON value"))?;
    serde_json::from_value(v).with_context(|| format!("--sweep {field}={value}"))
}

fn ablation(a: &Ablation) -> Result<()> {
    let c = &a.common;
    let sweeps: Vec<String> =
        if a.sweep.is_empty() { DEFAULT_SWEEPS.map(String::from).to_vec() } else { a.sweep.clone() };
    let mut table = String::from(
        "| Hyperparameter | Value | Trials | Collision-free reach | Tangle-free | Tangle-free (along) | Time/step (s) | Median time (s) | Evaluations/step | Steps retried | Length / optimum, median | Smoothness |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    // The sweeps share their default value: a setting equal to one already run reuses its trials
    // (same config, same seed: the same run) instead of running them again.
    let mut runs: Vec<(SamplerConfig, Vec<tmpd_bench::TrialRecord>)> = Vec::new();
    for sweep in &sweeps {
        let (field, values) =
            sweep.split_once('=').with_context(|| format!("--sweep '{sweep}': expected FIELD=v1,v2,..."))?;
        for value in values.split(',').map(str::trim) {
            let sampler = with_field(&SamplerConfig::tmpd(), field, value)?;
            let same = runs.iter().find(|r| r.0 == sampler).map(|r| r.1.clone());
            let spec = spec(
                &Common {
                    planners: c.planners.clone(),
                    out: c.out.clone(),
                    model: c.model.clone(),
                    ompl_log: None,
                    config: c.config.clone(),
                    vetoes: c.vetoes.clone(),
                    ..*c
                },
                &[PlannerKind::Tmpd],
                LifelongConfig::default(),
                Some(sampler.clone()),
            )?;
            let records = match same {
                Some(records) => records,
                None => {
                    let dir = c.out.join(format!("{field}={value}"));
                    let records = execute(&spec, &dir, &format!("{field}={value}"))?;
                    runs.push((sampler, records.clone()));
                    records
                }
            };
            let all: Vec<&tmpd_bench::TrialRecord> = records.iter().collect();
            let m = report::summarize(&all, &spec.cfg);
            let evaluations = m.sampling.and_then(|s| s.evaluations_mean).map_or("–".into(), |e| format!("{e:.1}"));
            let retried = m.sampling.map_or("–".into(), |s| format!("{:.1} %", 100.0 * s.retried));
            let ratio = m.length_ratio.map_or("–".into(), |r| format!("{:.3}", r.median));
            table += &format!(
                "| {field} | {value} | {} | {:.1} % | {:.1} % | {:.1} % | {:.2} ± {:.2} | {:.3} | {evaluations} | {retried} | {ratio} | {:.1} ± {:.1} |\n",
                m.trials,
                100.0 * m.reach,
                100.0 * m.tangle_free,
                100.0 * m.tangle_free_along,
                m.time_s.mean,
                m.time_s.std,
                m.time_s.median,
                m.smoothness.mean,
                m.smoothness.std
            );
        }
    }
    write_text_atomic(&c.out.join("table.md"), &table)?;
    print!("{table}");
    Ok(())
}
