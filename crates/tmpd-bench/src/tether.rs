//! The physical cable over benchmark trials (`tmpd bench lifelong --simulate-tether`): every
//! trial's executed steps are replayed by the robot dragging a simulated cable, which settles after
//! each step and is checked against the planner's tether model.

use crate::error::{BenchError, Result};
use crate::lifelong::{TrialRecord, points};
use crate::report::{MeanStdMedian, with_median};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use tmpd_diffusion::PlannerKind;
use tmpd_geom::{Scene, Vec2};
use tmpd_io::write_text_atomic;
use tmpd_tether::{CableConfig, simulate};

/// One simulated step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TetherStep {
    /// The settled cable is in the taut tether's exact homotopy class.
    pub agrees: bool,
    /// Hausdorff distance between the settled cable and the taut tether (m).
    pub hausdorff: f64,
    /// The cable came to rest within the settle time.
    pub settled: bool,
    /// Smallest segment–obstacle distance during the step (m; ≥ 0: no tunnelling).
    pub min_clearance: f64,
    /// Substeps simulated.
    pub steps: u64,
    /// Simulated seconds.
    pub sim_time_s: f64,
    /// Wall-clock seconds (the pull test's apart, in `pull_wall_time_s`).
    pub wall_time_s: f64,
    /// With friction: the pull test's wall-clock seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pull_wall_time_s: Option<f64>,
    /// With friction: the simulated `T_robot / T_base` of the settled cable's pull test (issue 20;
    /// `tmpd_tether::SimReport::tension_ratio`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension_ratio: Option<f64>,
    /// With friction: `e^{μθ}` of the taut tether at the stop.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub capstan_ratio: Option<f64>,
}

/// The simulated steps of one trial record (its collision-free executed prefix).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TetherTrial {
    /// Trial index.
    pub trial: usize,
    /// Planner.
    pub planner: PlannerKind,
    /// One entry per simulated step.
    pub steps: Vec<TetherStep>,
    /// Why the simulation stopped early, if it did.
    pub error: Option<String>,
}

/// Simulates the steps of `rec` that were executed collision-free, in order, with one cable.
pub fn simulate_record(rec: &TrialRecord, cfg: &CableConfig) -> Result<TetherTrial> {
    let scene = Scene::from_json_value(&rec.scene)?;
    let mut path = vec![Vec2::new(rec.anchor[0], rec.anchor[1])];
    let mut breaks = Vec::new();
    for s in rec.steps.iter().take_while(|s| s.collision_free && s.path.len() > 1 && s.error.is_none()) {
        path.extend_from_slice(&points(&s.path)[1..]);
        breaks.push(path.len() - 1);
    }
    let (steps, error) = if path.len() < 2 {
        (Vec::new(), None)
    } else {
        match simulate(&scene, &path, &breaks, cfg, &mut |_| {}) {
            Ok(reports) => (
                reports
                    .into_iter()
                    .map(|r| TetherStep {
                        agrees: r.agrees,
                        hausdorff: r.hausdorff,
                        settled: r.settled,
                        min_clearance: r.min_clearance,
                        steps: r.steps,
                        sim_time_s: r.sim_time_s,
                        wall_time_s: r.wall_time_s,
                        pull_wall_time_s: r.pull_wall_time_s,
                        tension_ratio: r.tension_ratio,
                        capstan_ratio: r.capstan_ratio,
                    })
                    .collect(),
                None,
            ),
            Err(e) => (Vec::new(), Some(e.to_string())),
        }
    };
    Ok(TetherTrial { trial: rec.trial, planner: rec.planner, steps, error })
}

/// One planner's agreement figures.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TetherSummary {
    /// Trials simulated (with at least one step) and steps simulated.
    pub trials: usize,
    /// Steps simulated.
    pub steps: usize,
    /// Fraction of steps whose settled cable is in the taut tether's class.
    pub agreement: f64,
    /// Fraction of steps whose cable came to rest within the settle time.
    pub settled: f64,
    /// Hausdorff distance cable ↔ taut tether over the steps (m).
    pub hausdorff: MeanStdMedian,
    /// Largest Hausdorff distance (m).
    pub hausdorff_max: f64,
    /// Smallest segment–obstacle distance over every substep (m).
    pub min_clearance: f64,
    /// Simulated seconds per wall-clock second (one core), median over steps.
    pub real_time_factor_median: f64,
    /// Records whose simulation failed, with the reason.
    pub errors: Vec<String>,
    /// With friction: Spearman's rank correlation between the predicted (`capstan_ratio`) and
    /// the simulated (`tension_ratio`) tension ratios over the steps that have both.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tension_spearman: Option<f64>,
}

/// Summaries per planner.
pub fn summarize(trials: &[TetherTrial]) -> BTreeMap<&'static str, TetherSummary> {
    let mut by: BTreeMap<&'static str, Vec<&TetherTrial>> = BTreeMap::new();
    for t in trials {
        by.entry(t.planner.name()).or_default().push(t);
    }
    by.into_iter()
        .map(|(name, ts)| {
            let steps: Vec<&TetherStep> = ts.iter().flat_map(|t| &t.steps).collect();
            let n = steps.len().max(1) as f64;
            let frac = |f: &dyn Fn(&TetherStep) -> bool| steps.iter().filter(|s| f(s)).count() as f64 / n;
            let h: Vec<f64> = steps.iter().map(|s| s.hausdorff).collect();
            let rtf: Vec<f64> = steps.iter().map(|s| s.sim_time_s / s.wall_time_s.max(1e-9)).collect();
            let summary = TetherSummary {
                trials: ts.iter().filter(|t| !t.steps.is_empty()).count(),
                steps: steps.len(),
                agreement: frac(&|s| s.agrees),
                settled: frac(&|s| s.settled),
                hausdorff: with_median(&h),
                hausdorff_max: h.iter().copied().fold(0.0, f64::max),
                min_clearance: steps.iter().map(|s| s.min_clearance).fold(f64::INFINITY, f64::min),
                real_time_factor_median: with_median(&rtf).median,
                errors: ts.iter().filter_map(|t| t.error.as_ref().map(|e| format!("trial {}: {e}", t.trial))).collect(),
                tension_spearman: {
                    let (p, m): (Vec<f64>, Vec<f64>) =
                        steps.iter().filter_map(|s| s.capstan_ratio.zip(s.tension_ratio)).unzip();
                    spearman(&p, &m)
                },
            };
            (name, summary)
        })
        .collect()
}

/// Ranks of `x` from 1 (ties get their mean rank).
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
            j += 1;
        }
        for &k in &idx[i..=j] {
            r[k] = 0.5 * (i + j) as f64 + 1.0;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation of `a` and `b` (Pearson's on their ranks); `None` with fewer than
/// two pairs or a constant side.
pub fn spearman(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.len() != b.len() || a.len() < 2 {
        return None;
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let mean = (a.len() as f64 + 1.0) / 2.0;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in ra.iter().zip(&rb) {
        sab += (x - mean) * (y - mean);
        saa += (x - mean) * (x - mean);
        sbb += (y - mean) * (y - mean);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

/// Simulates every record (in parallel, one record per core), writes `dir/tether.jsonl` and adds
/// `"tether_sim"` (per planner) to `dir/results.json`. `progress(done, total)` after each record.
pub fn simulate_run(
    records: &[TrialRecord],
    cfg: &CableConfig,
    dir: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<BTreeMap<&'static str, TetherSummary>> {
    let done = std::sync::atomic::AtomicUsize::new(0);
    let trials: Vec<TetherTrial> = records
        .par_iter()
        .map(|r| {
            let t = simulate_record(r, cfg);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, records.len());
            t
        })
        .collect::<Result<_>>()?;
    let jsonl = dir.join("tether.jsonl");
    let json_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| BenchError::Json { path, source }
    };
    let mut lines = String::new();
    for t in &trials {
        lines.push_str(&serde_json::to_string(t).map_err(json_err(&jsonl))?);
        lines.push('\n');
    }
    write_text_atomic(&jsonl, &lines)?;
    let summary = summarize(&trials);
    let results_path = dir.join("results.json");
    let text = tmpd_io::read_text("results file", &results_path)?;
    let mut results: serde_json::Value = serde_json::from_str(&text).map_err(json_err(&results_path))?;
    if let Some(obj) = results.as_object_mut() {
        obj.insert("tether_sim".into(), serde_json::json!({ "config": cfg, "planners": summary }));
    }
    let text = serde_json::to_string_pretty(&results).map_err(json_err(&results_path))?;
    write_text_atomic(&results_path, &text)?;
    Ok(summary)
}

/// The agreement table in markdown.
pub fn table_md(summary: &BTreeMap<&'static str, TetherSummary>) -> String {
    let mut s = String::from(
        "| Planner | steps | agreement | settled | Hausdorff median (m) | Hausdorff max (m) | min clearance (m) | × real time |\n|---|---|---|---|---|---|---|---|\n",
    );
    for (name, t) in summary {
        s.push_str(&format!(
            "| {name} | {} | {:.1} % | {:.1} % | {:.4} | {:.4} | {:.4} | {:.0} |\n",
            t.steps,
            100.0 * t.agreement,
            100.0 * t.settled,
            t.hausdorff.median,
            t.hausdorff_max,
            t.min_clearance,
            t.real_time_factor_median
        ));
    }
    s
}
