//! Our RRTConnect on ≥ 200 seeded queries (40 random benchmark scenes × the 5 steps of their
//! trials, robot radius 0.05), with the queries written out so that `bench/peers/ompl/run.sh`
//! runs OMPL's RRTConnect on exactly the same ones.
//!
//! `cargo bench -p tmpd-plan --bench rrt_queries -- DIR` writes `DIR/queries.txt` and
//! `DIR/ours.txt` (one `ok|fail time_s` line per query).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;
use tmpd_geom::{SceneGenConfig, Shape, TrialConfig, base_map, derive_seed, random_scene, sample_trial};
use tmpd_plan::{PlanRequest, Planner, RrtConnect, RrtConnectConfig, StopCondition};

fn main() {
    let dir = std::env::args().skip(1).find(|a| !a.starts_with('-')).unwrap_or_else(|| "target/rrt-queries".into());
    std::fs::create_dir_all(&dir).expect("output folder");
    let base = base_map("dense2d").expect("embedded map");
    let radius = 0.05;
    let mut queries = Vec::new();
    for s in 0..40u64 {
        let scene = random_scene(&base, &SceneGenConfig::default(), 1000 + s);
        let t = sample_trial(&scene, &TrialConfig::default(), 1000 + s).expect("trial");
        let mut from = t.anchor;
        for &g in &t.waypoints {
            queries.push((scene.clone(), from, g));
            from = g;
        }
    }
    let mut text = format!("{}\n", queries.len());
    for (scene, a, b) in &queries {
        let (lo, hi) = (scene.bounds.min, scene.bounds.max);
        writeln!(
            text,
            "{} {radius} {} {} {} {} {} {} {} {}",
            scene.obstacles.len(),
            a.x,
            a.y,
            b.x,
            b.y,
            lo.x,
            lo.y,
            hi.x,
            hi.y
        )
        .ok();
        for o in &scene.obstacles {
            match o.shape {
                Shape::Circle { center, radius } => writeln!(text, "c {} {} {radius} 0", center.x, center.y).ok(),
                Shape::Box { center, half_extents } => {
                    writeln!(text, "b {} {} {} {}", center.x, center.y, half_extents.x, half_extents.y).ok()
                }
            };
        }
    }
    std::fs::write(format!("{dir}/queries.txt"), text).expect("write queries");
    // Same budget as OMPL: a 1 s time limit and no iteration limit; range 0.3.
    let mut planner = RrtConnect { cfg: RrtConnectConfig { max_extension: 0.3, max_iterations: usize::MAX } };
    let mut out = String::new();
    let mut times = Vec::new();
    for (k, (scene, a, b)) in queries.iter().enumerate() {
        let req = PlanRequest { scene, robot_radius: radius, start: *a, goal: *b, tether: None };
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(11, k as u64));
        let t0 = std::time::Instant::now();
        let r = planner.plan(&req, &StopCondition::time(1.0), &mut rng);
        let t = t0.elapsed().as_secs_f64();
        writeln!(out, "{} {t:.9}", if r.is_ok() { "ok" } else { "fail" }).ok();
        times.push(t);
    }
    std::fs::write(format!("{dir}/ours.txt"), out).expect("write results");
    times.sort_by(f64::total_cmp);
    println!("{} queries; median time {:.6} s -> {dir}/ours.txt", queries.len(), times[times.len() / 2]);
}
