//! The figures of a benchmark run pick a trial that has what they show, and pictures explain
//! themselves (a legend naming every layer and both kinds of obstacle).
#![allow(clippy::unwrap_used, missing_docs)]

use tmpd_bench::PlannerKind;
use tmpd_bench::figures::{candidate_pool_trial, side_by_side_trial};
use tmpd_bench::lifelong::{StepRecord, TrialRecord};
use tmpd_bench::render::{Layer, Panel, render_panels};
use tmpd_geom::{Bounds, Obstacle, Scene, Vec2};

fn step(path: Vec<[f64; 2]>) -> StepRecord {
    let planned = !path.is_empty();
    StepRecord {
        path,
        time_s: 0.1,
        reached: planned,
        collision_free: true,
        tangle_free: true,
        max_abs_winding: 0.0,
        tangle_free_along: true,
        max_abs_winding_along: Some(0.0),
        optimal_length: None,
        tether_length: 0.5,
        max_tether_length_along: Some(0.5),
        within_tether_length: None,
        stats: None,
        error: (!planned).then(|| "no path".to_string()),
    }
}

fn record(trial: usize, planner: PlannerKind, steps: Vec<StepRecord>) -> TrialRecord {
    TrialRecord {
        trial,
        planner,
        seed: 0,
        scene: serde_json::Value::Null,
        anchor: [0.0, 0.0],
        waypoints: vec![[0.5, 0.0], [0.5, 0.5]],
        robot_radius: 0.05,
        steps,
        reach: false,
        tangle_free: false,
        tangle_free_along: false,
        topo_energy: 0.0,
        within_tether_length: None,
    }
}

#[test]
fn figures_skip_a_first_trial_where_tmpd_planned_no_step() {
    let moved = || vec![step(vec![[0.0, 0.0], [0.5, 0.0]]), step(vec![])];
    let records = vec![
        record(0, PlannerKind::Tmpd, vec![step(vec![])]),
        record(0, PlannerKind::Mpd, moved()),
        record(1, PlannerKind::Tmpd, moved()),
        record(1, PlannerKind::Mpd, moved()),
        record(2, PlannerKind::Tmpd, moved()),
    ];
    assert_eq!(candidate_pool_trial(&records), Some(1));
    assert_eq!(side_by_side_trial(&records), Some(1), "the first trial where every planner moved");
    // No trial where TMPD planned: no candidate figure; the planners' figure falls back to the
    // first trial.
    let stuck: Vec<TrialRecord> = (0..2)
        .map(|i| record(i, PlannerKind::Tmpd, vec![step(vec![])]))
        .chain([record(1, PlannerKind::Mpd, moved())])
        .collect();
    assert_eq!(candidate_pool_trial(&stuck), None);
    assert_eq!(side_by_side_trial(&stuck), Some(0));
    assert_eq!(side_by_side_trial(&[]), None);
}

#[test]
fn a_picture_with_named_layers_has_a_legend_of_layers_and_obstacles() {
    let scene = Scene::new(
        Bounds::square(1.0),
        vec![
            Obstacle::circle(Vec2::new(-0.5, 0.0), 0.2).with_fixed(true),
            Obstacle::rect(Vec2::new(0.5, 0.0), Vec2::new(0.1, 0.1)).with_fixed(false),
        ],
    );
    let path = vec![Vec2::new(-0.8, -0.8), Vec2::new(0.0, -0.8), Vec2::new(0.8, 0.8)];
    let layers = vec![
        Layer::Candidates { paths: vec![path.clone()] }.named("samples of the last step"),
        Layer::Path { points: path.clone(), color: 0 }.named("executed path"),
        Layer::Taut { points: path.clone() }.named("taut tether"),
        Layer::Anchor { at: path[0] }.named("anchor"),
        Layer::Goals { points: path[1..].to_vec() }.named("goals, in visiting order"),
    ];
    let dir = std::env::temp_dir().join(format!("tmpd-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("legend.svg");
    render_panels(&[Panel { title: "a title".into(), scene: &scene, layers: layers.clone() }], &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    let texts: Vec<&str> = text
        .split("<text")
        .skip(1)
        .filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0.trim()))
        .collect();
    for label in [
        "samples of the last step",
        "executed path",
        "taut tether",
        "anchor",
        "goals, in visiting order",
        "base-map obstacle",
        "added obstacle",
        "1",
        "2",
    ] {
        assert!(texts.contains(&label), "the picture lacks '{label}': {texts:?}");
    }
    // Bitmaps have no text, so no legend; the picture is still drawn.
    let png = dir.join("legend.png");
    render_panels(&[Panel { title: String::new(), scene: &scene, layers }], &png).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() > 0);
    std::fs::remove_dir_all(&dir).unwrap();
}
