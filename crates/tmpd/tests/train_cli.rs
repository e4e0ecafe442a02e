//! `tmpd train`: a tiny run writes the model, log and checkpoint; rerunning resumes; bad input fails.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tmpd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tmpd")).args(args).output().expect("runs")
}

/// A fresh folder for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tmpd-train-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes a dataset of `n` straight trajectories of `horizon` waypoints, one context each.
fn straight_dataset(path: &Path, n: usize, horizon: usize) {
    let mut d = tmpd_expert::Dataset { horizon, ..Default::default() };
    for i in 0..n {
        let y = i as f32 / n as f32 - 0.5;
        let along = |k: usize| if horizon < 2 { 0.0 } else { k as f32 / (horizon - 1) as f32 };
        d.points.extend((0..horizon).map(|k| [-0.8 + 1.6 * along(k), y]));
        d.start.push([-0.8, y]);
        d.goal.push([0.8, y]);
        d.context.push(i as i64);
    }
    std::fs::write(path, d.to_safetensors(Default::default()).unwrap()).unwrap();
}

/// The steps of `log.csv`'s rows, after checking its header and that every row has four fields.
fn logged_steps(log: &Path) -> Vec<usize> {
    let text = std::fs::read_to_string(log).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("step,train_loss,val_loss,elapsed_s"));
    lines
        .map(|row| {
            assert_eq!(row.split(',').count(), 4, "{row}");
            row.split(',').next().unwrap().parse().unwrap()
        })
        .collect()
}

#[test]
fn a_dataset_too_short_for_the_network_is_an_error_naming_the_file() {
    let d = scratch("short");
    let data = d.join("short.safetensors");
    straight_dataset(&data, 4, 1);
    let out = d.join("run").to_string_lossy().into_owned();
    let r = tmpd(&["train", "--data", &data.to_string_lossy(), "--out", &out, "--steps", "1", "--quiet"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && !err.contains("panicked"), "{err}");
    assert!(err.contains("short.safetensors") && err.contains("horizon"), "{err}");
}

#[test]
fn fine_tuning_on_data_of_another_horizon_is_an_error_naming_both_files() {
    let d = scratch("mismatch");
    let data = d.join("h16.safetensors");
    straight_dataset(&data, 4, 16);
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/dense2d.safetensors");
    let out = d.join("run").to_string_lossy().into_owned();
    let r = tmpd(&["train", "--data", &data.to_string_lossy(), "--out", &out, "--init", shipped, "--quiet"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && !err.contains("panicked"), "{err}");
    assert!(err.contains("h16.safetensors") && err.contains("dense2d.safetensors"), "{err}");
    assert!(err.contains("horizon 64") && err.contains("horizon 16"), "{err}");
}

#[test]
fn a_resumed_run_logs_each_step_once() {
    let d = scratch("journal");
    let data = d.join("d.safetensors");
    straight_dataset(&data, 8, 16);
    let (ds, out) = (data.to_string_lossy().into_owned(), d.join("run"));
    let os = out.to_string_lossy().into_owned();
    let train = |steps: &str| {
        let r = tmpd(&[
            "train",
            "--data",
            &ds,
            "--out",
            &os,
            "--steps",
            steps,
            "--eval-every",
            "2",
            "--batch",
            "4",
            "--quiet",
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    };
    train("4");
    assert_eq!(logged_steps(&out.join("log.csv")), [2, 4]);
    // Killed after logging step 6 but before its checkpoint, in the middle of the next row.
    let mut log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    log += "6,0.5,0.5,99.0\n8,0.4";
    std::fs::write(out.join("log.csv"), log).unwrap();
    train("6");
    assert_eq!(logged_steps(&out.join("log.csv")), [2, 4, 6]);
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    assert!(!log.contains("99.0"), "the row written after the checkpoint was dropped: {log}");
}

#[test]
fn train_writes_model_and_resumes() {
    let d = std::env::temp_dir().join(format!("tmpd-train-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let data = d.join("d.safetensors");
    let ds = data.to_string_lossy().into_owned();
    assert!(tmpd(&["data", "--contexts", "4", "--per-context", "3", "--out", &ds, "--quiet"]).status.success());
    let out = d.join("run");
    let os = out.to_string_lossy().into_owned();
    let r =
        tmpd(&["train", "--data", &ds, "--out", &os, "--steps", "4", "--eval-every", "2", "--batch", "4", "--quiet"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for f in ["model.safetensors", "model.json", "log.csv", "checkpoint.json", "checkpoint-4.safetensors"] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert!(!out.join("checkpoint-2.safetensors").exists(), "old checkpoints are removed");
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    assert_eq!(log.lines().count(), 3, "{log}");
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("model.json")).unwrap()).unwrap();
    assert_eq!(model["unet"]["horizon"], 64);
    assert!(model["training"]["data_sha256"].as_str().unwrap().len() == 64);
    // Resume to 6 steps.
    let r =
        tmpd(&["train", "--data", &ds, "--out", &os, "--steps", "6", "--eval-every", "2", "--batch", "4", "--quiet"]);
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("resuming at step 4"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(std::fs::read_to_string(out.join("log.csv")).unwrap().lines().count() == 4);
    // Another seed in the same folder is refused; a bad dataset is a clear error.
    let r = tmpd(&["train", "--data", &ds, "--out", &os, "--seed", "9", "--batch", "4", "--quiet"]);
    assert!(!r.status.success() && String::from_utf8_lossy(&r.stderr).contains("other data or parameters"));
    // Fine-tuning: --init starts from the trained model (its weights, so the first validation
    // loss is the model's own, not a fresh network's) and records where it started.
    let model_file = out.join("model.safetensors").to_string_lossy().into_owned();
    let (ft, fresh) = (d.join("ft"), d.join("fresh"));
    let args = |o: &std::path::Path| {
        vec!["train".to_string(), "--data".into(), ds.clone(), "--out".into(), o.to_string_lossy().into_owned()]
            .into_iter()
            .chain(["--steps", "2", "--eval-every", "2", "--batch", "4", "--quiet"].map(String::from))
            .collect::<Vec<_>>()
    };
    let run = |mut a: Vec<String>, extra: &[&str]| {
        a.extend(extra.iter().map(|s| s.to_string()));
        let r = Command::new(env!("CARGO_BIN_EXE_tmpd")).args(&a).output().unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    };
    run(args(&ft), &["--init", &model_file]);
    run(args(&fresh), &[]);
    let json = |p: std::path::PathBuf| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let ft_model = json(ft.join("model.json"));
    assert_eq!(ft_model["training"]["init"], model_file.as_str());
    assert_eq!(ft_model["normalizer"], model["normalizer"]);
    let val = |m: &serde_json::Value| m["training"]["val_loss"].as_f64().unwrap();
    assert!(val(&ft_model) != val(&json(fresh.join("model.json"))));
    let r = tmpd(&["train", "--data", &ds, "--out", &d.join("ft2").to_string_lossy(), "--init", &ds, "--quiet"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("model config") && !err.contains("panicked"), "{err}");
    std::fs::write(d.join("bad.safetensors"), b"nonsense").unwrap();
    let r = tmpd(&["train", "--data", &d.join("bad.safetensors").to_string_lossy(), "--out", &os, "--quiet"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("invalid dataset") && !err.contains("panicked"), "{err}");
}
