//! `tmpd bench view DIR`: one self-contained HTML page of a run (no server, no network, the data
//! inlined): the table, and per trial and planner the scene, each step's path, the taut tether
//! after it, |W| per obstacle and the verdicts, with a step slider and a filter for failed steps.

use crate::error::{BenchError, Result};
use crate::lifelong::{TrialRecord, replay_steps};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tmpd_geom::{Scene, Shape, Vec2};

const PAGE: &str = include_str!("view.html");

/// Coordinates rounded to 0.1 mm, flattened: what the page draws.
fn flat(points: &[Vec2]) -> Vec<f64> {
    let r = |x: f64| (x * 1e4).round() / 1e4;
    points.iter().flat_map(|p| [r(p.x), r(p.y)]).collect()
}

fn round3(x: f64) -> f64 {
    (x * 1e3).round() / 1e3
}

/// The scene as the page draws it: bounds and `[kind, cx, cy, r]` / `[kind, cx, cy, hx, hy]`.
fn scene_json(scene: &Scene) -> Value {
    let obstacles: Vec<Value> = scene
        .obstacles
        .iter()
        .map(|o| match o.shape {
            Shape::Circle { center, radius } => json!(["c", center.x, center.y, radius]),
            Shape::Box { center, half_extents } => json!(["b", center.x, center.y, half_extents.x, half_extents.y]),
        })
        .collect();
    let b = scene.bounds;
    json!({"bounds": [b.min.x, b.min.y, b.max.x, b.max.y], "obstacles": obstacles})
}

/// One trial of one planner, replayed step by step for the taut tether and |W| after each step.
fn trial_json(rec: &TrialRecord, scene: &Scene) -> Result<Value> {
    let mut steps = Vec::new();
    replay_steps(scene, rec, &mut |_, s, path, tether, _| {
        let failed = !(s.reached && s.collision_free && s.tangle_free);
        steps.push(json!({
            "path": flat(path),
            "taut": flat(&tether.taut()),
            "w": tether.winding().iter().map(|w| round3(w.abs())).collect::<Vec<_>>(),
            "reached": s.reached,
            "collision_free": s.collision_free,
            "tangle_free": s.tangle_free,
            "tangle_free_along": s.tangle_free_along,
            "max_w": round3(s.max_abs_winding),
            "max_w_along": s.max_abs_winding_along.map(round3),
            "time_s": s.time_s,
            "length_ratio": s.optimal_length.filter(|&o| o > 0.0).map(|o| round3(tmpd_geom::polyline_length(path) / o)),
            "tether_length": round3(tether.taut_length()),
            "error": s.error,
            "failed": failed,
        }));
        Ok(())
    })?;
    Ok(json!({
        "trial": rec.trial,
        "planner": rec.planner.name(),
        "label": rec.planner.label(),
        "reach": rec.reach,
        "tangle_free": rec.tangle_free,
        "steps": steps,
    }))
}

/// Writes `DIR/index.html` from `DIR/results.json` and `DIR/trials.jsonl`; returns its path.
pub fn write_view(dir: &Path) -> Result<PathBuf> {
    let results_path = dir.join("results.json");
    let results: Value = serde_json::from_str(&tmpd_io::read_text("results file", &results_path)?)
        .map_err(|source| BenchError::Json { path: results_path.clone(), source })?;
    let mut records = crate::runner::read_trials(&dir.join("trials.jsonl"))?;
    records.sort_by_key(|r| (r.trial, r.planner));
    // One scene per trial (every planner runs the same one), with its anchor and goals.
    let mut scenes: BTreeMap<usize, Value> = BTreeMap::new();
    let mut runs = Vec::new();
    for rec in &records {
        let scene = Scene::from_json_value(&rec.scene)?;
        scenes.entry(rec.trial).or_insert_with(|| {
            let mut v = scene_json(&scene);
            v["anchor"] = json!(rec.anchor);
            v["waypoints"] = json!(rec.waypoints);
            v
        });
        runs.push(trial_json(rec, &scene)?);
    }
    let data = json!({
        "title": dir.display().to_string(),
        "config": results["config"],
        "planners": results["planners"],
        "labels": crate::PlannerKind::ALL.iter().map(|k| (k.name(), k.label())).collect::<BTreeMap<_, _>>(),
        "scenes": scenes,
        "runs": runs,
    });
    // `</` inside a script would end it: JSON allows the escaped slash.
    let text = serde_json::to_string(&data)
        .map_err(|source| BenchError::Json { path: dir.join("index.html"), source })?
        .replace("</", "<\\/");
    let page = PAGE.replace("/*DATA*/null", &text);
    let out = dir.join("index.html");
    tmpd_io::write_text_atomic(&out, &page)?;
    Ok(out)
}
