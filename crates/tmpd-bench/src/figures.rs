//! The paper's figures from trial records: the planners on one trial side by side (Fig. 5) and
//! TMPD's candidate pool with the chosen path and its taut tether (Fig. 4).

use crate::error::{BenchError, Result};
use crate::lifelong::{LifelongConfig, TrialRecord, make_trial, replay, run_trial};
use crate::render::{Layer, Panel, render_panels};
use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Arc;
use tmpd_diffusion::PlannerKind;
use tmpd_diffusion::{DiffusionModel, SamplerConfig, TmpdPlanner};
use tmpd_geom::{Scene, Vec2};

/// The trial Fig. 5 shows: the first in which every planner executed a step, so that every panel
/// has a path to compare; else the first trial of the records. `None` without records.
pub fn side_by_side_trial(records: &[TrialRecord]) -> Option<usize> {
    let trials: BTreeSet<usize> = records.iter().map(|r| r.trial).collect();
    let moved = |i: usize| records.iter().filter(|r| r.trial == i).all(|r| r.steps.iter().any(|s| s.path.len() > 1));
    trials.iter().copied().find(|&i| moved(i)).or_else(|| trials.first().copied())
}

/// The trial Fig. 4 shows: the first in which TMPD planned a step (the figure draws a step's
/// candidate pool). `None` when TMPD planned no step of any trial.
pub fn candidate_pool_trial(records: &[TrialRecord]) -> Option<usize> {
    records
        .iter()
        .filter(|r| r.planner == PlannerKind::Tmpd && r.steps.iter().any(|s| !s.path.is_empty()))
        .map(|r| r.trial)
        .min()
}

/// Fig. 5: every planner's executed history (blue) and final taut tether (red) on trial `i`.
pub fn side_by_side(records: &[TrialRecord], i: usize, out: &Path) -> Result<()> {
    let mine: Vec<&TrialRecord> = records.iter().filter(|r| r.trial == i).collect();
    let Some(first) = mine.first() else { return Err(BenchError::NoRecords { trial: i }) };
    let scene = Scene::from_json_value(&first.scene)?;
    let mut panels = Vec::new();
    for r in &mine {
        let (history, taut) = replay(&scene, r)?;
        let verdict = if r.tangle_free {
            "tangle-free"
        } else if r.reach {
            "TANGLED"
        } else {
            "did not reach"
        };
        panels.push(Panel {
            title: format!("{} — {verdict}", r.planner.label()),
            scene: &scene,
            layers: vec![Layer::Path { points: history, color: 0 }, Layer::Taut { points: taut }],
        });
    }
    render_panels(&panels, out)
}

/// Fig. 4: TMPD on trial `i` again, at the step whose back-end evaluated the most classes: the
/// history so far (blue), all guided samples (grey), the chosen path (green) and the taut tether
/// after it (red).
pub fn candidate_pool(
    cfg: &LifelongConfig,
    seed: u64,
    i: usize,
    model: &Arc<DiffusionModel>,
    sampler: Option<&SamplerConfig>,
    out: &Path,
) -> Result<()> {
    let mut planner = TmpdPlanner::new(model.clone());
    if let Some(s) = sampler {
        planner.cfg.sampler = s.clone();
    }
    /// The step shown: the one whose back-end evaluated the most classes.
    struct Shown {
        score: (usize, usize),
        history: Vec<Vec2>,
        samples: Vec<Vec<Vec2>>,
        chosen: Vec<Vec2>,
        taut: Vec<Vec2>,
    }
    let mut best: Option<Shown> = None;
    run_trial(cfg, seed, i, PlannerKind::Tmpd, &mut planner, &mut |k, p: &TmpdPlanner, tether| {
        let Some(d) = &p.last else { return };
        let chosen = d.chosen().to_vec();
        let score = (d.selection.evaluated, d.selection.classes.len());
        if best.as_ref().is_none_or(|b| b.score < score) {
            let mut after = tether.clone();
            let taut = if after.extend(&chosen[1..]).is_ok() { after.taut() } else { Vec::new() };
            best = Some(Shown { score, history: tether.history().to_vec(), samples: d.samples.clone(), chosen, taut });
            let _ = k;
        }
    })?;
    let Some(Shown { score: (evaluated, classes), history, samples, chosen, taut }) = best else {
        return Err(BenchError::NoPlannedStep { trial: i });
    };
    let (scene, _, _) = make_trial(cfg, seed, i)?;
    let panel = Panel {
        title: format!("TMPD: {} samples, {classes} classes, {evaluated} evaluated", samples.len()),
        scene: &scene,
        layers: vec![
            Layer::Candidates { paths: samples }.named("guided samples"),
            Layer::Path { points: history, color: 0 }.named("executed path so far"),
            Layer::Path { points: chosen, color: 1 }.named("chosen path"),
            Layer::Taut { points: taut }.named("taut tether after it"),
        ],
    };
    render_panels(&[panel], out)
}
