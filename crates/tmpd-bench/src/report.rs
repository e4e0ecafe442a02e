//! Metrics over trial records (paper Sec. V-A, "Evaluation Metrics") and the tables.

use crate::lifelong::{LifelongConfig, TrialRecord, points, replay_steps};
use serde::Serialize;
use std::collections::BTreeMap;
use tmpd_diffusion::PlannerKind;
use tmpd_geom::{Scene, polyline_length, resample_polyline, smoothness};
use tmpd_topo::CapstanVeto;

/// Mean and standard deviation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MeanStd {
    /// Mean (0 with no values).
    pub mean: f64,
    /// Population standard deviation.
    pub std: f64,
}

/// Mean, standard deviation and median.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MeanStdMedian {
    /// Mean.
    pub mean: f64,
    /// Population standard deviation.
    pub std: f64,
    /// Median.
    pub median: f64,
}

fn mean_std(v: &[f64]) -> MeanStd {
    if v.is_empty() {
        return MeanStd::default();
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    MeanStd { mean, std: (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt() }
}

pub(crate) fn with_median(v: &[f64]) -> MeanStdMedian {
    let MeanStd { mean, std } = mean_std(v);
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let median = match s.len() {
        0 => 0.0,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    };
    MeanStdMedian { mean, std, median }
}

/// One planner's row of the table.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PlannerSummary {
    /// Trials run.
    pub trials: usize,
    /// Fraction of trials that reached every waypoint without collision.
    pub reach: f64,
    /// Fraction of trials that reached every waypoint and never tangled.
    pub tangle_free: f64,
    /// Fraction of trials that reached every waypoint and never tangled at any instant (every
    /// vertex of every step, issue 16).
    pub tangle_free_along: f64,
    /// Planning time per step (every attempted step).
    pub time_s: MeanStdMedian,
    /// `J_topo` of the final taut tether, over the reached trials.
    pub topo_energy: MeanStd,
    /// Length of one step's path, over the steps of the reached trials.
    pub path_length: MeanStd,
    /// Smoothness of one step's path (resampled), over the steps of the reached trials.
    pub smoothness: MeanStd,
    /// Median `max |W|` after the last step, over the reached trials.
    pub final_max_abs_winding_median: f64,
    /// Each step's length over the optimal tangle-free length from the same start and tether
    /// (`StepRecord::optimal_length`), over the steps of the reached trials that have one; `None`
    /// for records without the ground truth.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length_ratio: Option<MeanMedianP90>,
    /// Length of the final taut tether, over the reached trials (`None` for records without it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_tether_length: Option<MeanMedianP90>,
    /// Under a tether length budget: fraction of trials that reached every waypoint with the
    /// tether never longer than the budget.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub within_tether_length: Option<f64>,
    /// TMPD with `candidates: diffusion+topo-vg`: fraction of its planned steps whose path was one
    /// of Topo-VG's candidates.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chose_topo_vg: Option<f64>,
    /// Diffusion planners: what their planned steps drew (from each step's `stats`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sampling: Option<SamplingSummary>,
    /// The capstan ratio `e^{μθ}` of the final taut tether (θ: its total wrap angle), over the
    /// reached trials (issue 20); `None` where no trial reached.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capstan: Option<CapstanSummary>,
}

/// How hard the final tether holds by friction (issue 20): by the capstan equation the robot
/// pulls `e^{μθ}` times the anchor's tension to slide it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CapstanSummary {
    /// Friction coefficient (`LifelongConfig::capstan`, `tmpd bench --mu`).
    pub mu: f64,
    /// The tension ratio a tether must stay under (`--max-tension-ratio`).
    pub max_ratio: f64,
    /// `e^{μθ}` of the final taut tether, over the reached trials.
    pub ratio: MeanMedianP90,
    /// Fraction of the trials that reached every waypoint with a final ratio below `max_ratio`.
    pub under: f64,
}

/// The total wrap angle of a record's final taut tether (its executed steps replayed).
fn final_wrap(rec: &TrialRecord) -> Option<f64> {
    let scene = Scene::from_json_value(&rec.scene).ok()?;
    let mut last = None;
    replay_steps(&scene, rec, &mut |_, _, _, tether, ok| {
        if ok {
            last = Some(tether.wrap_angles().iter().sum::<f64>());
        }
        Ok(())
    })
    .ok()?;
    last
}

/// [`CapstanSummary`] over `records`, `None` where none reached.
fn capstan(records: &[&TrialRecord], at: CapstanVeto) -> Option<CapstanSummary> {
    let ratios: Vec<f64> =
        records.iter().filter(|r| r.reach).filter_map(|r| final_wrap(r)).map(|w| (at.mu * w).exp()).collect();
    Some(CapstanSummary {
        mu: at.mu,
        max_ratio: at.max_ratio,
        ratio: mean_median_p90(&ratios)?,
        under: ratios.iter().filter(|&&r| r < at.max_ratio).count() as f64 / records.len().max(1) as f64,
    })
}

/// What the diffusion planners' steps drew, over the steps that planned (issue 17).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SamplingSummary {
    /// Steps with `stats`.
    pub steps: usize,
    /// Fraction of them that drew a retry batch.
    pub retried: f64,
    /// Fraction of them with a batch that retraced the history (TMPD's unwinding samples).
    pub retraced: f64,
    /// Batches per step: median, 90th percentile (nearest rank), maximum.
    pub batches_median: f64,
    /// See `batches_median`.
    pub batches_p90: f64,
    /// See `batches_median`.
    pub batches_max: usize,
    /// Samples drawn per step, mean.
    pub samples_mean: f64,
    /// Collision-free samples per step, mean.
    pub free_samples_mean: f64,
    /// Network evaluations per step, mean (absent from records that predate the count).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evaluations_mean: Option<f64>,
    /// Fraction of the trials none of whose steps drew a retry batch: trials the first batches
    /// alone decided.
    pub trials_without_retry: f64,
}

/// [`SamplingSummary`] of the steps whose stats count batches; `None` when none do.
fn sampling(records: &[&TrialRecord]) -> Option<SamplingSummary> {
    let stats: Vec<&tmpd_plan::PlanStats> = records
        .iter()
        .flat_map(|r| r.steps.iter())
        .filter_map(|s| s.stats.as_ref().filter(|st| st.batches.is_some()))
        .collect();
    let n = stats.len();
    if n == 0 {
        return None;
    }
    let share = |f: &dyn Fn(&tmpd_plan::PlanStats) -> bool| stats.iter().filter(|s| f(s)).count() as f64 / n as f64;
    let batches: Vec<f64> = stats.iter().map(|s| s.batches.unwrap_or(0) as f64).collect();
    let b = mean_median_p90(&batches)?;
    let mean = |f: &dyn Fn(&tmpd_plan::PlanStats) -> usize| stats.iter().map(|s| f(s) as f64).sum::<f64>() / n as f64;
    Some(SamplingSummary {
        steps: n,
        retried: share(&|s| s.retries.unwrap_or(0) > 0),
        retraced: share(&|s| s.retraced.unwrap_or(0) > 0),
        batches_median: b.median,
        batches_p90: b.p90,
        batches_max: stats.iter().filter_map(|s| s.batches).max().unwrap_or(0),
        samples_mean: mean(&|s| s.samples.unwrap_or(0)),
        free_samples_mean: mean(&|s| s.free_samples.unwrap_or(0)),
        evaluations_mean: stats.iter().all(|s| s.evaluations.is_some()).then(|| mean(&|s| s.evaluations.unwrap_or(0))),
        trials_without_retry: records
            .iter()
            .filter(|r| r.steps.iter().all(|s| s.stats.as_ref().is_none_or(|st| st.retries.unwrap_or(0) == 0)))
            .count() as f64
            / records.len() as f64,
    })
}

/// Mean, median and 90th percentile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MeanMedianP90 {
    /// Mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// 90th percentile (nearest rank).
    pub p90: f64,
}

/// [`MeanMedianP90`] of `xs`; `None` when empty.
fn mean_median_p90(xs: &[f64]) -> Option<MeanMedianP90> {
    if xs.is_empty() {
        return None;
    }
    let mut s = xs.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = |q: f64| s[((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1];
    Some(MeanMedianP90 { mean: s.iter().sum::<f64>() / s.len() as f64, median: with_median(&s).median, p90: rank(0.9) })
}

/// Summarises one planner's records, judged by `cfg` (its smoothness points and capstan setting).
pub fn summarize(records: &[&TrialRecord], cfg: &LifelongConfig) -> PlannerSummary {
    let smoothness_points = cfg.smoothness_points;
    let n = records.len();
    let frac = |k: usize| if n == 0 { 0.0 } else { k as f64 / n as f64 };
    let times: Vec<f64> = records.iter().flat_map(|r| r.steps.iter().map(|s| s.time_s)).collect();
    let reached: Vec<&&TrialRecord> = records.iter().filter(|r| r.reach).collect();
    let paths: Vec<Vec<tmpd_geom::Vec2>> =
        reached.iter().flat_map(|r| r.steps.iter().map(|s| points(&s.path))).collect();
    let lengths: Vec<f64> = paths.iter().map(|p| polyline_length(p)).collect();
    let smooth: Vec<f64> = paths.iter().map(|p| smoothness(&resample_polyline(p, smoothness_points))).collect();
    let energies: Vec<f64> = reached.iter().map(|r| r.topo_energy).collect();
    let ratios: Vec<f64> = reached
        .iter()
        .flat_map(|r| r.steps.iter())
        .filter_map(|s| s.optimal_length.filter(|&o| o > 0.0).map(|o| polyline_length(&points(&s.path)) / o))
        .collect();
    let final_lengths: Vec<f64> =
        reached.iter().filter_map(|r| r.steps.last().map(|s| s.tether_length)).filter(|&l| l > 0.0).collect();
    let chose: Vec<bool> =
        records.iter().flat_map(|r| r.steps.iter()).filter_map(|s| s.stats.as_ref()?.chose_topo_vg).collect();
    let last_w: Vec<f64> = reached.iter().filter_map(|r| r.steps.last().map(|s| s.max_abs_winding)).collect();
    PlannerSummary {
        trials: n,
        reach: frac(reached.len()),
        tangle_free: frac(records.iter().filter(|r| r.tangle_free).count()),
        tangle_free_along: frac(records.iter().filter(|r| r.tangle_free_along).count()),
        time_s: with_median(&times),
        topo_energy: mean_std(&energies),
        path_length: mean_std(&lengths),
        smoothness: mean_std(&smooth),
        final_max_abs_winding_median: with_median(&last_w).median,
        length_ratio: mean_median_p90(&ratios),
        final_tether_length: mean_median_p90(&final_lengths),
        within_tether_length: records
            .iter()
            .any(|r| r.within_tether_length.is_some())
            .then(|| frac(records.iter().filter(|r| r.within_tether_length == Some(true)).count())),
        chose_topo_vg: (!chose.is_empty()).then(|| chose.iter().filter(|&&c| c).count() as f64 / chose.len() as f64),
        sampling: sampling(records),
        capstan: capstan(records, cfg.capstan),
    }
}

/// Summaries of every planner in `records`, keyed by name.
pub fn summarize_all(records: &[TrialRecord], cfg: &LifelongConfig) -> BTreeMap<&'static str, PlannerSummary> {
    PlannerKind::ALL
        .iter()
        .filter_map(|&k| {
            let mine: Vec<&TrialRecord> = records.iter().filter(|r| r.planner == k).collect();
            (!mine.is_empty()).then(|| (k.name(), summarize(&mine, cfg)))
        })
        .collect()
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// Table II's layout (Table I's too, with the tangle-free column meaning "never tangled").
/// Under a tether length budget, a last column: the trials that kept within it.
pub fn table_md(summaries: &BTreeMap<&'static str, PlannerSummary>) -> String {
    let budget = summaries.values().any(|m| m.within_tether_length.is_some());
    let mut s = String::from(
        "| Method | Trials | Collision-free reach | Tangle-free | Tangle-free (along) | Time/step (s) | Median time (s) | Topo-energy | Path length | Length / optimum (median) | Smoothness |",
    );
    s += if budget { " Within tether length |\n" } else { "\n" };
    s += "|---|---|---|---|---|---|---|---|---|---|---|";
    s += if budget { "---|\n" } else { "\n" };
    for k in PlannerKind::ALL {
        if let Some(m) = summaries.get(k.name()) {
            s += &format!(
                "| {} | {} | {} | {} | {} | {:.2} ± {:.2} | {:.3} | {:.2} ± {:.2} | {:.3} ± {:.2} | {} | {:.1} ± {:.1} |",
                k.label(),
                m.trials,
                pct(m.reach),
                pct(m.tangle_free),
                pct(m.tangle_free_along),
                m.time_s.mean,
                m.time_s.std,
                m.time_s.median,
                m.topo_energy.mean,
                m.topo_energy.std,
                m.path_length.mean,
                m.path_length.std,
                m.length_ratio.map_or("—".into(), |r| format!("{:.3}", r.median)),
                m.smoothness.mean,
                m.smoothness.std
            );
            if budget {
                s += &format!(" {} |", m.within_tether_length.map_or("—".into(), pct));
            }
            s += "\n";
        }
    }
    s
}
