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
use tmpd_diffusion::{Candidates, DiffusionModel, Prior, SamplerConfig, VetoKind};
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
    /// Settings of single planners (`tmpd bench --config PLANNER=JSON`), merged into their
    /// defaults after the run's own (sampler, veto, budget, candidates).
    pub settings: Vec<(PlannerKind, serde_json::Value)>,
    /// When the tethered planners check the veto (default: at the end, the paper's); both rates
    /// are reported either way.
    pub veto: VetoMode,
    /// Which vetoes the tethered planners apply (issue 20; default: the paper's winding veto);
    /// the capstan veto's μ and K are `cfg.capstan`, at which results are reported too.
    pub vetoes: VetoKind,
    /// TMPD's candidate source (default: the paper's, diffusion only).
    pub candidates: Candidates,
    /// Runs only the trials whose index ≡ `index` (mod `count`) (`tmpd bench --shard I/N`);
    /// `tmpd bench merge` puts the shards back together.
    pub shard: Option<Shard>,
    /// Trials run at once: `None` runs the classical planners' trials on all threads and the
    /// diffusion planners' one at a time (each uses every core, as the timing targets assume).
    pub jobs: Option<usize>,
}

/// One shard of a run: trials `i` with `i % count == index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// This shard, from 0.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl Shard {
    /// Whether trial `i` is this shard's.
    pub fn has(&self, i: usize) -> bool {
        i % self.count == self.index
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    /// `I/N` with `0 ≤ I < N`.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("expected a shard I/N with 0 <= I < N, got '{s}'");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl RunSpec {
    /// The trials this run (or shard) runs.
    pub fn trial_indices(&self) -> Vec<usize> {
        (0..self.trials).filter(|&i| self.shard.is_none_or(|s| s.has(i))).collect()
    }

    /// Builds planner `k` from the registry, with the run's sampler for the diffusion planners.
    pub fn planner(&self, k: PlannerKind) -> Result<Box<dyn Planner + Send>> {
        let mut overrides = match (&self.sampler, k.uses_model()) {
            (Some(s), true) => json!({ "sampler": s }),
            _ => serde_json::Value::Null,
        };
        k.add_veto_mode(&mut overrides, self.veto);
        k.add_veto_kind(&mut overrides, self.vetoes, self.cfg.capstan);
        if self.cfg.tether_length.is_some() {
            k.add_tether_length(&mut overrides, self.cfg.tether_length);
        }
        if k == PlannerKind::Tmpd && self.candidates != Candidates::Diffusion {
            overrides["candidates"] = json!(self.candidates);
        }
        for (_, patch) in self.settings.iter().filter(|(p, _)| *p == k) {
            tmpd_diffusion::registry::merge_settings(&mut overrides, patch);
        }
        let model = self.model.clone().map(|m| m as Arc<dyn Prior>);
        Ok(k.build(model, &overrides)?)
    }

    /// The configuration as recorded in `config.json` and `results.json`.
    pub fn config_json(&self) -> serde_json::Value {
        let mut v = json!({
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
        });
        if let Some(shard) = self.shard {
            v["shard"] = json!(shard);
        }
        // Only where set: a default run's config (and so its resume) is as before.
        if self.model.as_ref().is_some_and(|m| m.fast_kernels()) {
            v["fast_kernels"] = json!(true);
        }
        v
    }
}

/// The records of a finished run's `trials.jsonl` (an invalid line is an error naming it).
pub fn read_trials(path: &Path) -> Result<Vec<TrialRecord>> {
    let text = tmpd_io::read_text("trials file", path)?;
    let parse = |(i, line): (usize, &str)| {
        serde_json::from_str(line).map_err(|source| tmpd_io::IoError::Record { path: path.into(), line: i + 1, source })
    };
    Ok(text.lines().enumerate().map(parse).collect::<std::result::Result<_, _>>()?)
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
    let trials = spec.trial_indices();
    records.retain(|r| spec.planners.contains(&r.planner) && trials.contains(&r.trial));
    let todo: Vec<(PlannerKind, usize)> = spec
        .planners
        .iter()
        .flat_map(|&k| trials.iter().map(move |&i| (k, i)))
        .filter(|&(k, i)| !records.iter().any(|r| r.planner == k && r.trial == i))
        .collect();
    let total = spec.planners.len() * trials.len();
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
    write_results_of(&spec.config_json(), &spec.cfg, dir, records)
}

/// `results.json` and `table.md` of a run whose `config.json` is `config`.
fn write_results_of(
    config: &serde_json::Value,
    cfg: &LifelongConfig,
    dir: &Path,
    records: &[TrialRecord],
) -> Result<()> {
    let summaries = summarize_all(records, cfg);
    let results = json!({
        "config": config,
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

/// `tmpd bench merge`: puts the shards in `dirs` (each a `tmpd bench --shard I/N` folder) back
/// into one run in `out` — `config.json` (without the shard), `trials.jsonl`, `results.json`,
/// `table.md` — after checking that they share one configuration, that every shard `0..N` is there
/// once, and that together they hold every trial of every planner exactly once. Returns the
/// records, sorted by planner then trial, the order of an unsharded run's results.
pub fn merge(out: &Path, dirs: &[std::path::PathBuf]) -> Result<Vec<TrialRecord>> {
    let err = |what: String| BenchError::Merge { what };
    let mut config: Option<serde_json::Value> = None;
    let mut seen: Vec<Option<&Path>> = Vec::new();
    let mut records: Vec<TrialRecord> = Vec::new();
    for dir in dirs {
        let path = dir.join("config.json");
        let text = tmpd_io::read_text("shard config", &path)?;
        let mut c: serde_json::Value =
            serde_json::from_str(&text).map_err(|source| BenchError::Json { path: path.clone(), source })?;
        let shard: Shard = c
            .as_object_mut()
            .and_then(|o| o.remove("shard"))
            .and_then(|s| serde_json::from_value(s).ok())
            .ok_or_else(|| err(format!("{} is not a shard (its config.json has no \"shard\")", dir.display())))?;
        match &config {
            None => config = Some(c),
            Some(first) if *first != c => {
                return Err(err(format!("{} has another configuration than {}", dir.display(), dirs[0].display())));
            }
            Some(_) => {}
        }
        if seen.is_empty() {
            seen = vec![None; shard.count];
        }
        if shard.count != seen.len() {
            return Err(err(format!("{} is a shard of {}, the first of {}", dir.display(), shard.count, seen.len())));
        }
        if let Some(other) = seen[shard.index] {
            return Err(err(format!(
                "{} and {} are both shard {}/{}",
                other.display(),
                dir.display(),
                shard.index,
                shard.count
            )));
        }
        seen[shard.index] = Some(dir);
        let (_, mine) = resume(&dir.join("trials.jsonl"))?;
        if let Some(r) = mine.iter().find(|r| !shard.has(r.trial)) {
            return Err(err(format!(
                "{} holds trial {}, not of its shard {}/{}",
                dir.display(),
                r.trial,
                shard.index,
                shard.count
            )));
        }
        records.extend(mine);
    }
    let config = config.ok_or_else(|| err("no shard given".into()))?;
    if let Some(i) = seen.iter().position(Option::is_none) {
        return Err(err(format!("shard {i}/{} is missing", seen.len())));
    }
    let trials = config["trials"].as_u64().unwrap_or(0) as usize;
    let planners: Vec<PlannerKind> = serde_json::from_value(config["planners"].clone())
        .map_err(|source| BenchError::Json { path: dirs[0].join("config.json"), source })?;
    records.sort_by_key(|r| (r.planner, r.trial));
    for w in records.windows(2) {
        if (w[0].planner, w[0].trial) == (w[1].planner, w[1].trial) {
            return Err(err(format!("trial {} of {} is in two shards", w[0].trial, w[0].planner)));
        }
    }
    for &k in &planners {
        if let Some(i) = (0..trials).find(|&i| !records.iter().any(|r| r.planner == k && r.trial == i)) {
            return Err(err(format!("trial {i} of {k} is in no shard (an unfinished shard: rerun it to resume)")));
        }
    }
    std::fs::create_dir_all(out).map_err(|source| BenchError::CreateDir { path: out.into(), source })?;
    let json_err = |source| BenchError::Json { path: out.join("config.json"), source };
    write_text_atomic(&out.join("config.json"), &serde_json::to_string_pretty(&config).map_err(json_err)?)?;
    let mut lines = String::new();
    for r in &records {
        let line =
            serde_json::to_string(r).map_err(|source| BenchError::Json { path: out.join("trials.jsonl"), source })?;
        lines += &line;
        lines.push('\n');
    }
    write_text_atomic(&out.join("trials.jsonl"), &lines)?;
    let cfg: LifelongConfig = serde_json::from_value(config["lifelong"].clone())
        .map_err(|source| BenchError::Json { path: dirs[0].join("config.json"), source })?;
    write_results_of(&config, &cfg, out, &records)?;
    Ok(records)
}
