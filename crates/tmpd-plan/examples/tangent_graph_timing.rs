//! Building the tangent graph of random benchmark scenes (issue target: ≤ 20 ms per scene):
//! `cargo run --release -p tmpd-plan --example tangent_graph_timing [-- SCENES]`.

use std::time::Instant;
use tmpd_geom::{SceneGenConfig, base_map, random_scene};
use tmpd_plan::TangentGraph;

fn main() {
    let scenes: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(20);
    let base = base_map("dense2d").expect("embedded map");
    let mut build = Vec::new();
    let mut bitangents = 0;
    for seed in 0..scenes {
        let scene = random_scene(&base, &SceneGenConfig::default(), seed);
        let t0 = Instant::now();
        let g = TangentGraph::new(&scene, 0.05).expect("graph");
        build.push(t0.elapsed().as_secs_f64());
        bitangents += g.num_bitangents();
    }
    build.sort_by(f64::total_cmp);
    println!(
        "tangent graph: {scenes} scenes, median {:.2} ms, max {:.2} ms, {:.0} collision-free bitangents per scene",
        1e3 * build[build.len() / 2],
        1e3 * build[build.len() - 1],
        bitangents as f64 / scenes as f64
    );
}
