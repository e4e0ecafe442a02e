//! `tmpd topo` against the independent Python implementation in `bench/peers/topo-check/`
//! (winding to 1e-9; taut tethers homotopic by an exact ray-crossing word, collision-free, no
//! longer than the input, bending only on obstacles) on scenes and paths our own tests never use.
#![allow(clippy::unwrap_used)]

use std::process::Command;

#[test]
fn topo_agrees_with_the_independent_checker() {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../bench/peers/topo-check/check.py");
    let out = Command::new("python3")
        .args([
            script,
            "--tmpd",
            env!("CARGO_BIN_EXE_tmpd"),
            "--scenes",
            "3",
            "--paths-per-scene",
            "8",
            "--seed",
            "4242",
        ])
        .output()
        .expect("python3 is part of every machine of this project (see README)");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains(" 0 failed"), "{text}");
}
