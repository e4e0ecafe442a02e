//! `tmpd plan` and `tmpd data`: outputs, determinism, resume, bad input.
#![allow(clippy::unwrap_used)]

mod common;

use common::{SCENE, dir, fails_with, s, tmpd};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs `tmpd` and fails the test, rather than hanging it, when the run takes more than `limit`.
fn tmpd_within(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tmpd"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("tmpd {} did not return within {limit:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn plan_prints_the_contract_json_for_every_planner() {
    let d = dir("plan");
    let scene = d.join("s.json");
    std::fs::write(&scene, SCENE).unwrap();
    // A tether that has wound 0.8 turns around the circle ending at (0.5, -0.3).
    let pts: Vec<String> = (0..=80)
        .map(|i| {
            let t = std::f64::consts::TAU * (0.8 * i as f64 / 80.0);
            format!("[{}, {}]", 0.5 * t.cos(), 0.5 * t.sin())
        })
        .collect();
    let tether = d.join("t.json");
    std::fs::write(&tether, format!("{{\"points\": [{}]}}", pts.join(","))).unwrap();
    let end = {
        let t = std::f64::consts::TAU * 0.8;
        format!("{},{}", 0.5 * t.cos(), 0.5 * t.sin())
    };
    let (sc, te) = (s(&scene), s(&tether));
    let run_with = |planner: &str, extra: &[&str]| {
        let args = ["plan", "--planner", planner, "--scene", &sc, "--start", &end, "--goal", "0.5,0.05"];
        tmpd(&[&args[..], &["--tether", &te, "--seed", "3"], extra].concat())
    };
    let run = |planner: &str| run_with(planner, &[]);
    for planner in ["rrt-connect", "topo-rrt", "topo-astar", "topo-vg"] {
        let out = run(planner);
        assert!(out.status.success(), "{planner}: {}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["planner"], planner);
        let path = v["path"].as_array().unwrap();
        assert!(path.len() >= 2);
        assert!((path.last().unwrap()[0].as_f64().unwrap() - 0.5).abs() < 1e-12);
        assert!(v["time_s"].as_f64().unwrap() >= 0.0 && v["stats"]["iterations"].as_u64().unwrap() > 0);
        let w = v["max_abs_winding"].as_f64().unwrap();
        assert_eq!(v["tangle_free"], w < 0.95);
        if planner != "rrt-connect" {
            assert_eq!(v["tangle_free"], true, "{planner}: {w}");
        }
        let again = run(planner);
        let v2: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
        assert_eq!(v["path"], v2["path"], "{planner} is deterministic for a seed");
        let along = v["max_abs_winding_along"].as_f64().unwrap();
        assert!(along >= w - 1e-9, "{planner}: the end is one of the instants");
        assert_eq!(v["tangle_free_along"], along < 0.95 && w < 0.95);
        if planner == "topo-vg" {
            // The k best classes: the plan first, then longer ones in other classes.
            let out = run_with(planner, &["--classes", "2"]);
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            let v4: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            let classes = v4["classes"].as_array().unwrap();
            assert!(!classes.is_empty() && classes.len() <= 2);
            assert_eq!(classes[0], v4["path"]);
        }
        if planner == "topo-astar" {
            // It prunes every state, which is the along check: `--veto along` plans the same path.
            let along_run = run_with(planner, &["--veto", "along"]);
            assert!(along_run.status.success(), "{}", String::from_utf8_lossy(&along_run.stderr));
            let v3: serde_json::Value = serde_json::from_slice(&along_run.stdout).unwrap();
            assert_eq!(v["path"], v3["path"]);
            assert_eq!(v3["tangle_free_along"], true);
        }
    }
}

#[test]
fn plan_rejects_bad_queries() {
    let d = dir("plan-bad");
    let scene = d.join("s.json");
    std::fs::write(&scene, SCENE).unwrap();
    let sc = s(&scene);
    let cases = [
        ("rrt-connect", "0,0", "0.5,0.5", "the start (0, 0) is in collision"),
        ("topo-astar", "-0.5,-0.5", "3,0", "the goal (3, 0)"),
        ("rrt-connect", "-0.5,nan", "0.5,0.5", "expected two finite numbers"),
        ("rrt-connect", "-0.5", "0.5,0.5", "expected two finite numbers"),
    ];
    for (planner, start, goal, needle) in cases {
        fails_with(&tmpd(&["plan", "--planner", planner, "--scene", &sc, "--start", start, "--goal", goal]), needle);
    }
    let tether = d.join("t.json");
    std::fs::write(&tether, r#"{"points": [[-0.5, -0.5], [-0.4, -0.5]]}"#).unwrap();
    fails_with(
        &tmpd(&[
            "plan",
            "--planner",
            "rrt-connect",
            "--scene",
            &sc,
            "--start",
            "-0.5,-0.6",
            "--goal",
            "0.5,0.5",
            "--tether",
            &s(&tether),
        ]),
        "not at the start",
    );
    // A goal walled in by boxes: no path, non-zero exit.
    let walled = d.join("w.json");
    std::fs::write(&walled, r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [
        {"type": "box", "center": [0.7, 0.5], "half_extents": [0.02, 0.22]}, {"type": "box", "center": [0.3, 0.5], "half_extents": [0.02, 0.22]},
        {"type": "box", "center": [0.5, 0.7], "half_extents": [0.22, 0.02]}, {"type": "box", "center": [0.5, 0.3], "half_extents": [0.22, 0.02]}]}"#).unwrap();
    fails_with(
        &tmpd(&[
            "plan",
            "--planner",
            "rrt-connect",
            "--scene",
            &s(&walled),
            "--start",
            "-0.5,-0.5",
            "--goal",
            "0.5,0.5",
            "--timeout",
            "1",
        ]),
        "found no path",
    );
}

fn sidecar(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p.with_extension("json")).unwrap()).unwrap()
}

#[test]
fn data_is_deterministic_resumable_and_documented() {
    let d = dir("data");
    let a = d.join("a.safetensors");
    let out = tmpd(&["data", "--contexts", "3", "--per-context", "4", "--seed", "5", "--out", &s(&a), "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let meta = sidecar(&a);
    assert_eq!(meta["trajectories"], 12);
    assert_eq!(meta["tensors"]["trajectories"], serde_json::json!([12, 64, 2]));
    let bytes = std::fs::read(&a).unwrap();
    let ds = tmpd_expert::Dataset::from_safetensors(&bytes).unwrap();
    assert_eq!((ds.len(), ds.horizon), (12, 64));
    assert_eq!(ds.context, vec![0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2]);
    // One thread gives the same file.
    let b = d.join("b.safetensors");
    assert!(
        tmpd(&[
            "data",
            "--contexts",
            "3",
            "--per-context",
            "4",
            "--seed",
            "5",
            "--out",
            &s(&b),
            "--threads",
            "1",
            "--quiet"
        ])
        .status
        .success()
    );
    assert!(std::fs::read(&b).unwrap() == bytes, "one thread gives the same bytes");
    // Resume: a journal holding context 1 and a torn line; the result is the same file.
    let c = d.join("c.safetensors");
    let header = serde_json::json!({"journal": "tmpd data", "map": "dense2d", "seed": 5,
        "config": tmpd_expert::DataConfig { contexts: 3, per_context: 4, ..Default::default() }});
    let scene = tmpd_geom::base_map("dense2d").unwrap();
    let cfg = tmpd_expert::DataConfig { contexts: 3, per_context: 4, ..Default::default() };
    let ctx1 = tmpd_expert::generate_context(&scene, &cfg, 5, 1).unwrap();
    std::fs::write(
        c.with_extension("partial.jsonl"),
        format!("{header}\n{}\n{{\"index\": 2, \"sta", serde_json::to_string(&ctx1).unwrap()),
    )
    .unwrap();
    let out = tmpd(&["data", "--contexts", "3", "--per-context", "4", "--seed", "5", "--out", &s(&c), "--quiet"]);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("resuming: 1 of 3"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::read(&c).unwrap() == bytes, "a resumed run gives the same bytes");
    assert!(!c.with_extension("partial.jsonl").exists(), "journal removed when done");
    // A journal from other parameters is refused, not mixed in.
    std::fs::write(c.with_extension("partial.jsonl"), "{\"journal\": \"tmpd data\", \"seed\": 99}\n").unwrap();
    fails_with(
        &tmpd(&["data", "--contexts", "3", "--per-context", "4", "--seed", "5", "--out", &s(&c), "--quiet"]),
        "other parameters",
    );
    fails_with(&tmpd(&["data", "--contexts", "0", "--out", &s(&c)]), "must be positive");
    fails_with(&tmpd(&["data", "--map", "atlantis", "--out", &s(&c)]), "unknown base map");
    fails_with(&tmpd(&["data", "--robot-radius", "NaN", "--out", &s(&c)]), "--robot-radius");
    // Corrupt files are clear errors.
    assert!(tmpd_expert::Dataset::from_safetensors(b"not a file").is_err());
}

#[test]
fn data_with_a_robot_radius_that_leaves_no_free_space_fails_at_once() {
    let d = dir("data-radius");
    let out = d.join("d.safetensors");
    let args = [
        "data",
        "--map",
        "dense2d",
        "--contexts",
        "2",
        "--per-context",
        "2",
        "--seed",
        "1",
        "--out",
        &s(&out),
        "--robot-radius",
        "1.5",
    ];
    let run = tmpd_within(&args, Duration::from_secs(60));
    fails_with(&run, "a robot of radius 1.5 has no free space");
    assert!(!out.exists() && !out.with_extension("partial.jsonl").exists(), "nothing written");
}

#[test]
fn data_refuses_a_journal_with_a_corrupt_record_instead_of_dropping_it() {
    let d = dir("data-journal");
    let out = d.join("j.safetensors");
    let header = serde_json::json!({"journal": "tmpd data", "map": "dense2d", "seed": 2,
        "config": tmpd_expert::DataConfig { contexts: 2, per_context: 1, ..Default::default() }});
    // A complete line that is no record: not an interruption's torn tail, so not dropped silently.
    let journal = out.with_extension("partial.jsonl");
    std::fs::write(&journal, format!("{header}\n{{\"index\": 0}}\n")).unwrap();
    let args = ["data", "--contexts", "2", "--per-context", "1", "--seed", "2", "--out", &s(&out), "--quiet"];
    fails_with(&tmpd_within(&args, Duration::from_secs(120)), "j.partial.jsonl line 2");
    assert!(!out.exists());
    assert!(std::fs::read_to_string(&journal).unwrap().contains("{\"index\": 0}"), "the journal is kept as it was");
}

#[test]
fn plan_keeps_the_tether_within_a_length_budget() {
    let d = dir("plan-budget");
    let scene = d.join("post.json");
    std::fs::write(&scene, r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "circle", "center": [0, 0], "radius": 0.3}]}"#).unwrap();
    // Half a turn over the top of the post, anchor on the left, robot on the right.
    let pts: Vec<String> = (0..=40)
        .map(|i| std::f64::consts::PI * (1.0 - i as f64 / 40.0))
        .map(|t| format!("[{}, {}]", 0.8 * t.cos(), 0.8 * t.sin()))
        .collect();
    let tether = d.join("t.json");
    std::fs::write(&tether, format!("{{\"points\": [{}]}}", pts.join(","))).unwrap();
    let (sc, te) = (s(&scene), s(&tether));
    let run = |planner: &str, extra: &[&str]| {
        let args = ["plan", "--planner", planner, "--scene", &sc, "--start", "0.8,0", "--goal", "-0.6,-0.4"];
        tmpd(&[&args[..], &["--tether", &te], extra].concat())
    };
    let json = |out: &Output| -> serde_json::Value {
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let free = json(&run("topo-vg", &[]));
    assert!(free["max_taut_length_along"].as_f64().unwrap() > 2.0, "the short way pulls the tether out");
    assert!(free.get("within_tether_length").is_none());
    let length = |v: &serde_json::Value| -> f64 {
        let p = v["path"].as_array().unwrap();
        p.windows(2)
            .map(|w| {
                (w[0][0].as_f64().unwrap() - w[1][0].as_f64().unwrap())
                    .hypot(w[0][1].as_f64().unwrap() - w[1][1].as_f64().unwrap())
            })
            .sum()
    };
    for planner in ["topo-vg", "topo-astar", "topo-rrt"] {
        let v = json(&run(planner, &["--tether-length", "2"]));
        assert!(v["max_taut_length_along"].as_f64().unwrap() <= 2.0 + 1e-9, "{planner}: {v}");
        assert_eq!(v["within_tether_length"], true, "{planner}");
        assert!(length(&v) > length(&free), "{planner}: a detour");
        assert!(v["taut_length"].as_f64().unwrap() < 1.0, "{planner}: it unwound the tether");
    }
    fails_with(&run("topo-vg", &["--tether-length", "1"]), "over the tether length budget 1");
    fails_with(&run("rrt-connect", &["--tether-length", "2"]), "--tether-length needs a tethered planner");
    fails_with(&run("topo-vg", &["--tether-length", "nan"]), "--tether-length must be a positive number");
    fails_with(&run("topo-vg", &["--candidates", "diffusion+topo-vg"]), "--candidates needs --planner tmpd");
    fails_with(&run("tmpd", &["--candidates", "topo-vg"]), "unknown candidate source 'topo-vg'");
    // TMPD with Topo-VG's classes in its pool, on the shipped model.
    let v = json(&run("tmpd", &["--candidates", "diffusion+topo-vg", "--tether-length", "2"]));
    assert!(v["stats"]["topo_vg_candidates"].as_u64().unwrap() >= 1, "{v}");
    assert_eq!(v["within_tether_length"], true, "{v}");
    assert_eq!(v["tangle_free"], true);
}
