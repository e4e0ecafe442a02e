//! `tmpd train`: a tiny run writes the model, log and checkpoint; rerunning resumes; bad input fails.
#![allow(clippy::unwrap_used)]

use std::process::{Command, Output};

fn tmpd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tmpd")).args(args).output().expect("runs")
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
