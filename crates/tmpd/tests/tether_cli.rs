//! `tmpd tether-sim` and `tmpd bench lifelong --simulate-tether`: contract fields, animation,
//! clear errors.
#![allow(clippy::unwrap_used)]

mod common;
use common::{SCENE, dir, fails_with, ok, s, tmpd};
use serde_json::Value;

/// Half a turn around the circle of `SCENE`, from the anchor (−0.7, 0).
fn half_wrap() -> String {
    let mut pts = vec![[-0.7, 0.0]];
    for k in 0..=40 {
        let a = std::f64::consts::PI * (1.0 - k as f64 / 40.0);
        pts.push([0.45 * a.cos(), 0.45 * a.sin()]);
    }
    serde_json::json!({ "points": pts }).to_string()
}

#[test]
fn tether_sim_reports_agreement_and_draws_the_cable() {
    let d = dir("tether-sim");
    std::fs::write(d.join("scene.json"), SCENE).unwrap();
    std::fs::write(d.join("path.json"), half_wrap()).unwrap();
    for out in ["anim.gif", "strip.svg", "strip.png"] {
        let text = ok(&tmpd(&[
            "tether-sim",
            "--scene",
            &s(&d.join("scene.json")),
            "--path",
            &s(&d.join("path.json")),
            "--out",
            &s(&d.join(out)),
        ]));
        let v: Value = serde_json::from_str(text.trim()).unwrap();
        assert_eq!(v["agrees"], true, "{v}");
        assert!(v["hausdorff"].as_f64().unwrap() <= 0.02, "{v}");
        assert!(v["steps"].as_u64().unwrap() > 0 && v["sim_time_s"].as_f64().unwrap() > 0.0);
        assert!(v["wall_time_s"].as_f64().unwrap() > 0.0);
        let cable = v["cable"].as_array().unwrap();
        assert_eq!(cable.len(), 200);
        assert_eq!(cable[0], serde_json::json!([-0.7, 0.0]));
        assert!(std::fs::metadata(d.join(out)).unwrap().len() > 1000);
    }
    let gif = std::fs::read(d.join("anim.gif")).unwrap();
    assert!(gif.starts_with(b"GIF8"));
}

#[test]
fn tether_sim_rejects_bad_inputs_clearly() {
    let d = dir("tether-sim-bad");
    std::fs::write(d.join("scene.json"), SCENE).unwrap();
    std::fs::write(d.join("through.json"), r#"{"points": [[-0.7, 0], [0.7, 0]]}"#).unwrap();
    std::fs::write(d.join("path.json"), half_wrap()).unwrap();
    std::fs::write(d.join("cfg.json"), r#"{"particles": 2}"#).unwrap();
    std::fs::write(d.join("typo.json"), r#"{"particels": 50}"#).unwrap();
    let run = |path: &str, extra: &[&str]| {
        let mut args = vec!["tether-sim", "--scene", &*s(&d.join("scene.json")).leak(), "--path"];
        args.push(s(&d.join(path)).leak());
        args.extend_from_slice(extra);
        tmpd(&args)
    };
    fails_with(&run("through.json", &[]), "through.json");
    fails_with(&run("path.json", &["--config", s(&d.join("cfg.json")).leak()]), "particles");
    fails_with(&run("path.json", &["--config", s(&d.join("typo.json")).leak()]), "particels");
    fails_with(&run("path.json", &["--speed", "NaN"]), "speed");
}

#[test]
fn lifelong_bench_simulates_the_tether_of_every_trial() {
    let d = dir("bench-tether");
    let out = d.join("run");
    ok(&tmpd(&[
        "bench",
        "lifelong",
        "--planners",
        "topo-rrt",
        "--trials",
        "2",
        "--seed",
        "1",
        "--out",
        &s(&out),
        "--no-figures",
        "--simulate-tether",
    ]));
    let results: Value = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let t = &results["tether_sim"]["planners"]["topo-rrt"];
    assert!(t["steps"].as_u64().unwrap() > 0, "{t}");
    assert_eq!(t["agreement"].as_f64().unwrap(), 1.0, "{t}");
    assert!(t["min_clearance"].as_f64().unwrap() >= 0.0, "{t}");
    let lines = std::fs::read_to_string(out.join("tether.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 2);
    assert!(t.get("tension_spearman").is_none() && !lines.contains("tension_ratio"), "frictionless: {t}");
    // With --mu the cable has friction: each step's two tension ratios, and their rank correlation.
    let out = d.join("run-mu");
    let args = ["bench", "lifelong", "--planners", "topo-rrt", "--trials", "2", "--seed", "1", "--no-figures"];
    ok(&tmpd(&[&args[..], &["--out", &s(&out), "--simulate-tether", "--mu", "0.3"]].concat()));
    let results: Value = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let t = &results["tether_sim"]["planners"]["topo-rrt"];
    assert_eq!(results["tether_sim"]["config"]["friction"], 0.3, "{results}");
    let rho = t["tension_spearman"].as_f64().unwrap();
    assert!((-1.0..=1.0).contains(&rho), "{t}");
    let trial: Value =
        serde_json::from_str(std::fs::read_to_string(out.join("tether.jsonl")).unwrap().lines().next().unwrap())
            .unwrap();
    let step = &trial["steps"][0];
    assert!(step["capstan_ratio"].as_f64().unwrap() >= 1.0, "{step}");
}

#[test]
fn tether_sim_with_friction_reports_both_tension_ratios() {
    let d = dir("tether-sim-mu");
    std::fs::write(d.join("scene.json"), SCENE).unwrap();
    std::fs::write(d.join("path.json"), half_wrap()).unwrap();
    let (scene, path) = (s(&d.join("scene.json")), s(&d.join("path.json")));
    let run = |extra: &[&str]| -> Value {
        let mut args = vec!["tether-sim", "--scene", &scene, "--path", &path];
        args.extend_from_slice(extra);
        serde_json::from_str(ok(&tmpd(&args)).trim()).unwrap()
    };
    let v = run(&["--mu", "0.3"]);
    let (predicted, measured) = (v["capstan_ratio"].as_f64().unwrap(), v["tension_ratio"].as_f64().unwrap());
    assert!(predicted > 1.2 && v["agrees"] == true, "{v}");
    assert!((measured / predicted - 1.0).abs() < 0.1, "the pull test slides the cable round the post: {v}");
    let free = run(&[]);
    assert!(free.get("capstan_ratio").is_none() && free["tension_ratio"].is_null(), "with --mu only: {free}");
    assert_eq!(free["friction"], 0.0);
    fails_with(&tmpd(&["tether-sim", "--scene", &scene, "--path", &path, "--mu=-1"]), "friction");
}
