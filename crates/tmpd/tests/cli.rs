//! The command line: outputs and bad input (clear message, non-zero exit, never a panic).
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn tmpd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tmpd")).args(args).output().expect("runs")
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("tmpd-cli-{}-{:?}", std::process::id(), std::thread::current().id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(d: &std::path::Path, name: &str, text: &str) -> String {
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

const SCENE: &str = r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "circle", "center": [0, 0], "radius": 0.2}]}"#;

fn fails_with(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "should fail: {err}");
    assert!(err.contains(needle), "stderr lacks '{needle}': {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn topo_reports_a_wrapped_tether() {
    let d = dir();
    let scene = write(&d, "s.json", SCENE);
    let pts: Vec<String> = (0..=300)
        .map(|i| {
            let t = 1.2 * std::f64::consts::TAU * i as f64 / 300.0;
            format!("[{}, {}]", 0.5 * t.cos(), 0.5 * t.sin())
        })
        .collect();
    let path = write(&d, "p.json", &format!("{{\"points\": [{}]}}", pts.join(",")));
    let out = tmpd(&["topo", "--scene", &scene, "--path", &path]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["winding"][0].as_f64().unwrap() - 1.2).abs() < 1e-9);
    assert!((v["taut_winding"][0].as_f64().unwrap() - 1.2).abs() < 1e-9);
    assert!((v["max_abs_winding"].as_f64().unwrap() - 1.2).abs() < 1e-9);
    assert_eq!(v["tangled"], true);
    assert!((v["energy"].as_f64().unwrap() - 1.44).abs() < 1e-9);
    assert!(v["taut_length"].as_f64().unwrap() < v["path_length"].as_f64().unwrap());
    assert!(v.get("wrap_angles").is_none() && v.get("capstan_ratio").is_none(), "only with --mu");
    let out = tmpd(&["topo", "--scene", &scene, "--path", &path, "--threshold", "1.3", "--mu", "0.3"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["tangled"], false);
    // The tether wraps 1.2 turns less the two tangent offsets acos(R/d) at its ends.
    let want = 1.2 * std::f64::consts::TAU - 2.0 * (0.2f64 / 0.5).acos();
    let total = v["wrap_total"].as_f64().unwrap();
    assert!((total - want).abs() < 1e-2, "{total} vs {want}");
    assert_eq!(v["wrap_angles"].as_array().unwrap().len(), 1);
    assert!((v["capstan_ratio"].as_f64().unwrap() - (0.3 * total).exp()).abs() < 1e-9);
    fails_with(&tmpd(&["topo", "--scene", &scene, "--path", &path, "--mu=-1"]), "--mu must be");
}

#[test]
fn bad_input_is_a_clear_error() {
    let d = dir();
    let scene = write(&d, "s.json", SCENE);
    let path = write(&d, "p.json", r#"{"points": [[-0.5, -0.5], [0.5, 0.5]]}"#);
    fails_with(
        &tmpd(&["topo", "--scene", &scene, "--path", &path]),
        "segment 0 (points 0-1) passes through obstacle 0",
    );
    let empty = write(&d, "e.json", r#"{"points": []}"#);
    fails_with(&tmpd(&["topo", "--scene", &scene, "--path", &empty]), "the path has no points");
    let bad = write(&d, "b.json", "{\"bounds\": [");
    fails_with(&tmpd(&["topo", "--scene", &bad, "--path", &path]), "invalid scene file");
    fails_with(&tmpd(&["topo", "--scene", &bad, "--path", &path]), "b.json");
    let unknown = write(&d, "u.json", r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [], "walls": []}"#);
    fails_with(&tmpd(&["render", "--scene", &unknown]), "walls: unknown field");
    let neg = write(
        &d,
        "n.json",
        r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "circle", "center": [0, 0], "radius": -1}]}"#,
    );
    fails_with(&tmpd(&["topo", "--scene", &neg, "--path", &path]), "obstacles[0].radius: must be positive");
    let oob = write(
        &d,
        "o.json",
        r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "box", "center": [5, 0], "half_extents": [0.1, 0.1]}]}"#,
    );
    fails_with(&tmpd(&["topo", "--scene", &oob, "--path", &path]), "obstacles[0].center");
    let outside = write(&d, "x.json", r#"{"points": [[0.5, 0.5], [1.5, 0.5]]}"#);
    fails_with(&tmpd(&["topo", "--scene", &scene, "--path", &outside]), "outside the scene bounds");
    fails_with(
        &tmpd(&["topo", "--scene", &d.join("missing.json").to_string_lossy(), "--path", &path]),
        "cannot read scene file",
    );
    fails_with(&tmpd(&["scene", "--seed", "1", "--map", "nowhere"]), "unknown base map");
    let free = write(&d, "f.json", r#"{"points": [[-0.5, -0.5], [0.5, -0.5]]}"#);
    fails_with(
        &tmpd(&["render", "--scene", &scene, "--path", &free, "--out", &d.join("x.bmp").to_string_lossy()]),
        "use .svg or .png",
    );
    // A colliding path can be drawn (to see what went wrong), but has no taut tether.
    let pic = d.join("collides.svg").to_string_lossy().into_owned();
    assert!(tmpd(&["render", "--scene", &scene, "--path", &path, "--out", &pic]).status.success());
    fails_with(
        &tmpd(&["render", "--scene", &scene, "--path", &path, "--taut", "--out", &pic]),
        "passes through obstacle 0",
    );
}

#[test]
fn scene_and_render_write_files() {
    let d = dir();
    let out = d.join("scene.json");
    assert!(tmpd(&["scene", "--seed", "7", "--out", &out.to_string_lossy()]).status.success());
    let printed = tmpd(&["scene", "--seed", "7"]);
    assert_eq!(std::fs::read(&out).unwrap(), printed.stdout, "deterministic, same text either way");
    let scene = write(&d, "s.json", SCENE);
    let path = write(&d, "p.json", r#"{"points": [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]}"#);
    for (ext, scene) in [("svg", scene.clone()), ("png", scene), ("gen.svg", out.to_string_lossy().into_owned())] {
        let pic = d.join(format!("r.{ext}"));
        let paths: &[&str] = if ext == "gen.svg" { &[] } else { &["--path", &path, "--taut"] };
        let r = tmpd(&[&["render", "--scene", &scene, "--out", &pic.to_string_lossy()], paths].concat());
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        assert!(std::fs::metadata(&pic).unwrap().len() > 1000);
    }
    // No temporary files left behind.
    assert!(std::fs::read_dir(&d).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().contains(".tmp")));
}

#[test]
fn plan_takes_the_capstan_veto_from_the_command_line() {
    // The tether went from the left over the top and round the right of the post to below it;
    // the goal is below-left. The short way on wraps the post by ~175° (e^{0.3θ} ≈ 2.5).
    let d = dir();
    let scene = write(&d, "s.json", SCENE);
    let tether = write(&d, "t.json", r#"{"points": [[-0.6, 0], [-0.3, 0.35], [0.3, 0.35], [0.5, 0], [0.3, -0.35]]}"#);
    let base = ["plan", "--planner", "topo-vg", "--scene", &scene, "--tether", &tether, "--start", "0.3,-0.35"];
    let run = |extra: &[&str]| {
        let mut args = base.to_vec();
        args.extend_from_slice(&["--goal", "-0.3,-0.35"]);
        args.extend_from_slice(extra);
        let out = tmpd(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let free = run(&["--mu", "0.3"]);
    assert!(free["capstan_ratio"].as_f64().unwrap() > 2.0 && free["tangle_free"] == true, "{free}");
    let vetoed = run(&["--veto", "capstan", "--mu", "0.3", "--max-tension-ratio", "2"]);
    assert!(vetoed["capstan_ratio"].as_f64().unwrap() < 2.0 && vetoed["slides"] == true, "{vetoed}");
    assert!(vetoed["max_capstan_ratio_along"].as_f64().unwrap() < 2.0, "{vetoed}");
    let both = run(&["--veto", "along,both", "--max-tension-ratio", "2"]);
    assert!(both["slides"] == true && both["tangle_free_along"] == true, "{both}");
    assert!(free.get("slides").is_some() && run(&[]).get("capstan_ratio").is_none(), "reported on request only");
    let fail = |extra: &[&str], needle: &str| {
        let mut args = base.to_vec();
        args.extend_from_slice(&["--goal", "-0.3,-0.35"]);
        args.extend_from_slice(extra);
        fails_with(&tmpd(&args), needle);
    };
    fail(&["--veto", "end,along"], "both end and along");
    fail(&["--veto", "capstan,winding"], "more than one of");
    fail(&["--veto", "capstan", "--max-tension-ratio", "1"], "--max-tension-ratio must be a number > 1");
    fail(&["--max-tension-ratio", "3"], "needs --veto capstan");
    fail(&["--veto", "capstn"], "invalid value");
    let mut args = base.to_vec();
    args[2] = "rrt-connect";
    args.extend_from_slice(&["--goal", "-0.3,-0.35", "--veto", "both"]);
    fails_with(&tmpd(&args), "needs a tethered planner");
}
