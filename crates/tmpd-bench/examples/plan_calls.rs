//! The Rust side of the Python overhead benchmark (`bench/python/overhead.py`): the same query
//! planned and judged `N` times by one planner of the registry, as `tmpd.Planner(name).plan(...)`
//! does it, and the median and minimum time per call.
//!
//! `cargo run --release -p tmpd-bench --example plan_calls -- PLANNER SCENE_SEED N`

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use tmpd_diffusion::{DiffusionModel, PlannerKind, Prior};
use tmpd_geom::{SceneGenConfig, Vec2, base_map, random_scene};
use tmpd_plan::{PlanRequest, StopCondition, judge};
use tmpd_topo::{DEFAULT_THRESHOLD, FreeSpace, TetherState};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let kind: PlannerKind = args.get(1).map_or("topo-vg", String::as_str).parse()?;
    let seed: u64 = args.get(2).map_or(Ok(0), |s| s.parse())?;
    let n: usize = args.get(3).map_or(Ok(100), |s| s.parse())?;
    let scene = random_scene(&base_map("dense2d")?, &SceneGenConfig::default(), seed);
    // The same free corners as the Python script: a grid scan from (-0.9, -0.9).
    let grid: Vec<Vec2> =
        (0..8).flat_map(|i| (0..8).map(move |j| Vec2::new(-0.9 + 0.05 * i as f64, -0.9 + 0.05 * j as f64))).collect();
    let start = *grid.iter().find(|p| scene.point_is_free(**p, 0.05)).ok_or("no free start")?;
    let goal = grid.iter().map(|p| -*p).find(|p| scene.point_is_free(*p, 0.05)).ok_or("no free goal")?;
    let model = if kind.uses_model() { Some(Arc::new(DiffusionModel::shipped()?) as Arc<dyn Prior>) } else { None };
    let mut planner = kind.build(model, &serde_json::Value::Null)?;
    let space = Arc::new(FreeSpace::new(&scene)?);
    let mut times = Vec::with_capacity(n);
    for _ in 0..n {
        let t0 = std::time::Instant::now();
        let tether = TetherState::new(space.clone(), start)?;
        let req = PlanRequest { scene: &scene, robot_radius: 0.05, start, goal, tether: Some(&tether) };
        req.validate()?;
        let out = planner.plan(&req, &StopCondition::time(30.0), &mut ChaCha8Rng::seed_from_u64(0))?;
        let report = judge(planner.name(), &tether, out, DEFAULT_THRESHOLD, None, None)?;
        std::hint::black_box(report);
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let out = serde_json::json!({"planner": kind.name(), "calls": n, "median_s": times[n / 2], "min_s": times[0]});
    println!("{out}");
    Ok(())
}
