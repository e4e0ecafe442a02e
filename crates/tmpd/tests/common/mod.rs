//! Helpers shared by the command-line tests.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the built `tmpd` binary.
pub fn tmpd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tmpd")).args(args).output().expect("runs")
}

/// A fresh temporary folder for one test.
pub fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tmpd-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// Asserts a clear failure: non-zero exit, `needle` in stderr, no panic.
pub fn fails_with(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "should fail: {err}");
    assert!(err.contains(needle), "stderr lacks '{needle}': {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// Asserts success and returns stdout.
pub fn ok(out: &Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "failed: {}\n{text}", String::from_utf8_lossy(&out.stderr));
    text
}

/// One circle in the unit square.
pub const SCENE: &str = r#"{"bounds": {"min": [-1, -1], "max": [1, 1]}, "obstacles": [{"type": "circle", "center": [0, 0], "radius": 0.2}]}"#;
