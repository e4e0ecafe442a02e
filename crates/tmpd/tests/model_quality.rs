//! A quality floor of the shipped model (not a timing): on ten fixed benchmark queries (Table I's
//! protocol, seed 0), MPD finds a collision-free path in at least nine.
#![allow(clippy::unwrap_used, missing_docs)]

mod common;

use common::{dir, ok, s, tmpd};

#[test]
fn the_shipped_model_gives_mpd_a_free_path_in_nine_of_ten_benchmark_queries() {
    let out = dir("model-quality").join("run");
    let args = ["bench", "single", "--planners", "mpd", "--trials", "10", "--seed", "0", "--no-figures", "--out"];
    ok(&tmpd(&[&args[..], &[&s(&out)]].concat()));
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let mpd = &results["planners"]["mpd"];
    assert_eq!(mpd["trials"], 10);
    let reach = mpd["reach"].as_f64().unwrap();
    assert!(reach >= 0.9, "MPD reached {reach} of the queries with the shipped model");
}
