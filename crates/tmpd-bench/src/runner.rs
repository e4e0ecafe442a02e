//! Runs trials × planners in parallel, appending each finished trial to `trials.jsonl` so that an
//! interrupted run resumes where it stopped, then writes `results.json` and `table.md`.

use crate::error::{BenchError, Result};
use crate::lifelong::{LifelongConfig, TrialRecord, run_trial};
use crate::report::{summarize_all, table_md};
use rayon::prelude::*;
use serde_json::json;
use std::path::Path;
use std::sync::{Arc, Mutex};
use tmpd_diffusion::PlannerKind;
use tmpd_diffusion::{Candidates, DiffusionModel, Prior, SamplerConfig};
use tmpd_io::{Journal, write_text_atomic};
use tmpd_plan::Planner;
use tmpd_topo::VetoMode;

/// What to run.
pub struct RunSpec {
    /// Trial generation and judging.
    pub cfg: LifelongConfig,
    /// Seed of the scenes, trials and planners.
    pub seed: u64,
    /// Number of trials.
    pub trials: usize,
    /// The planners.
    pub planners: Vec<PlannerKind>,
    /// The diffusion model, for MPD and TMPD.
    pub model: Option<Arc<DiffusionModel>>,
    /// Replaces the diffusion planners' sampling schedule.
    pub sampler: Option<SamplerConfig>,
    /// When the tethered planners check the veto (default: at the end, the paper's); both rates
    /// are reported either way.
    pub veto: VetoMode,
    /// TMPD's candidate source (default: the paper's, diffusion only).
    pub candidates: Candidates,
    /// Trials run at once: `None` runs the classical planners' trials on all threads and the
    /// diffusion planners' one at a time (each uses every core, as the timing targets assume).
    pub jobs: Option<usize>,
}

impl RunSpec {
    /// Builds planner `k` from the registry, with the run's sampler for the diffusion planners.
    pub fn planner(&self, k: PlannerKind) -> Result<Box<dyn Planner + Send>> {
        let mut overrides = match (&self.sampler, k.uses_model()) {
            (Some(s), true) => json!({ "sampler": s }),
            _ => serde_json::Value::Null,
        };
        k.add_veto_mode(&mut overrides, self.veto);
        if self.cfg.tether_length.is_some() {
            k.add_tether_length(&mut overrides, self.cfg.tether_length);
        }
        if k == PlannerKind::Tmpd && self.candidates != Candidates::Diffusion {
            overrides["candidates"] = json!(self.candidates);
        }
        let model = self.model.clone().map(|m| m as Arc<dyn Prior>);
        Ok(k.build(model, &overrides)?)
    }

    /// The configuration as recorded in `config.json` and `results.json`.
    pub fn config_json(&self) -> serde_json::Value {
        json!({
            "seed": self.seed,
            "trials": self.trials,
            "planners": self.planners.iter().map(|k| k.name()).collect::<Vec<_>>(),
            "lifelong": self.cfg,
            "sampler": self.sampler,
            // What each planner actually runs with, defaults included, and the robot radius the
            // benchmark plans and checks it at (the paper's relaxed 0.02 for Topo-A*).
            "settings": self.planners.iter().map(|&k| {
                let mut settings = self.planner(k).map(|p| p.settings()).unwrap_or_default();
                if let Some(obj) = settings.as_object_mut() {
                    obj.insert("robot_radius".into(), json!(k.benchmark_robot_radius()));
                }
                (k.name().to_string(), settings)
            }).collect::<serde_json::Map<_, _>>(),
            "model": self.model.as_ref().map(|m| serde_json::to_value(&m.config).unwrap_or_default()),
        })
    }
}

/// The journal of finished trials, `trials.jsonl`, with the trials an earlier run in the same
/// folder finished (a last line cut short by an interruption is dropped). It has no header: every
/// line is one self-contained trial record.
fn resume(path: &Path) -> Result<(Journal, Vec<TrialRecord>)> {
    Ok(Journal::open_json(path, None)?)
}

/// Runs (or resumes) `spec` into `dir`; `progress(done, total)` after every trial. Returns every
/// record, sorted by planner then trial.
pub fn run(spec: &RunSpec, dir: &Path, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Vec<TrialRecord>> {
    std::fs::create_dir_all(dir).map_err(|source| BenchError::CreateDir { path: dir.into(), source })?;
    let config = spec.config_json();
    let config_path = dir.join("config.json");
    let json_err = |source| BenchError::Json { path: config_path.clone(), source };
    if let Ok(old) = std::fs::read_to_string(&config_path) {
        let old: serde_json::Value = serde_json::from_str(&old).map_err(json_err)?;
        if old != config {
            return Err(BenchError::OtherRun { dir: dir.into() });
        }
    } else {
        write_text_atomic(&config_path, &serde_json::to_string_pretty(&config).map_err(json_err)?)?;
    }
    let jsonl = dir.join("trials.jsonl");
    let (journal, mut records) = resume(&jsonl)?;
    records.retain(|r| spec.planners.contains(&r.planner) && r.trial < spec.trials);
    let todo: Vec<(PlannerKind, usize)> = spec
        .planners
        .iter()
        .flat_map(|&k| (0..spec.trials).map(move |i| (k, i)))
        .filter(|&(k, i)| !records.iter().any(|r| r.planner == k && r.trial == i))
        .collect();
    let total = spec.planners.len() * spec.trials;
    let sink = Mutex::new((records.len(), Vec::new()));
    progress(records.len(), total);
    let one = |&(k, i): &(PlannerKind, usize)| -> Result<()> {
        let mut planner = spec.planner(k)?;
        let rec = run_trial(&spec.cfg, spec.seed, i, k, &mut *planner, &mut |_, _, _| {})
            .map_err(|e| BenchError::Trial { trial: i, planner: k, source: Box::new(e) })?;
        journal.append_json(&rec)?;
        let mut s = sink.lock().map_err(|_| BenchError::ThreadPanicked)?;
        s.0 += 1;
        s.1.push(rec);
        progress(s.0, total);
        Ok(())
    };
    let (diffusion, classical): (Vec<_>, Vec<_>) = todo.into_iter().partition(|(k, _)| k.uses_model());
    let pool = |jobs: usize| rayon::ThreadPoolBuilder::new().num_threads(jobs).build();
    let all_threads = rayon::current_num_threads();
    pool(spec.jobs.unwrap_or(all_threads))?.install(|| classical.par_iter().try_for_each(one))?;
    match spec.jobs {
        Some(j) if j > 1 => pool(j)?.install(|| diffusion.par_iter().try_for_each(one))?,
        _ => diffusion.iter().try_for_each(one)?,
    }
    let new = sink.into_inner().map_err(|_| BenchError::ThreadPanicked)?.1;
    records.extend(new);
    records.sort_by_key(|r| (r.planner, r.trial));
    write_results(spec, dir, &records)?;
    Ok(records)
}

/// `results.json` and `table.md` from the records.
pub fn write_results(spec: &RunSpec, dir: &Path, records: &[TrialRecord]) -> Result<()> {
    let summaries = summarize_all(records, spec.cfg.smoothness_points);
    let results = json!({
        "config": spec.config_json(),
        "planners": summaries,
        "definitions": {
            "reach": "fraction of trials in which every step's path reached its goal and kept the planner's robot radius clear of every obstacle (exact segment test)",
            "tangle_free": "fraction of trials that reached every goal and whose taut tether (of the whole executed history) stayed below W_th after every step",
            "tangle_free_along": "fraction of trials that reached every goal and whose tether stayed below W_th at every instant: max |W_hist + W_prefix| over every vertex of every step (exact: the winding of a straight segment moves monotonically); 0 for records written before the field",
            "time_s": "wall-clock planning time per step, every attempted step",
            "topo_energy": "J_topo = sum over obstacles of Phi(|W|) of the final taut tether, over reached trials",
            "path_length": "Euclidean length of one step's path, over the steps of reached trials",
            "smoothness": "sum ||q[i+1] - 2 q[i] + q[i-1]|| / dt^2 over the step's path resampled to smoothness_points points by arc length, dt = 1/(smoothness_points - 1), over the steps of reached trials",
        },
    });
    let path = dir.join("results.json");
    let text =
        serde_json::to_string_pretty(&results).map_err(|source| BenchError::Json { path: path.clone(), source })?;
    write_text_atomic(&path, &text)?;
    write_text_atomic(&dir.join("table.md"), &table_md(&summaries))?;
    Ok(())
}
