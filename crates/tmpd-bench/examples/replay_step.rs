//! Replays one TMPD step of a lifelong run and shows what the planner saw: the diagnostic of a
//! step that tangled or failed.
//!
//! `cargo run --release -p tmpd-bench --example replay_step -- DIR/trials.jsonl TRIAL STEP [OUT]`
//! re-plans step STEP of trial TRIAL (the earlier steps executed as recorded, the step's own seed),
//! prints the pool, its classes and the choice, and with OUT writes `OUT/scene.json`,
//! `OUT/history.json` and `OUT/s{k}.json` / `OUT/free{k}.json` for `tmpd render`.
#![allow(clippy::unwrap_used)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use tmpd_bench::TrialRecord;
use tmpd_bench::lifelong::points;
use tmpd_diffusion::{DiffusionModel, TmpdPlanner};
use tmpd_geom::{Scene, Vec2, derive_seed, path_to_json_string};
use tmpd_plan::{PlanRequest, Planner, StopCondition};
use tmpd_topo::{FreeSpace, TetherState};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (file, trial, step): (&str, usize, usize) = (&args[1], args[2].parse().unwrap(), args[3].parse().unwrap());
    let out = args.get(4);
    let rec: TrialRecord = std::fs::read_to_string(file)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<TrialRecord>(l).unwrap())
        .find(|r| r.trial == trial && r.planner.name() == "tmpd")
        .expect("no such TMPD trial in the file");
    let scene = Scene::from_json_value(&rec.scene).unwrap();
    let space = Arc::new(FreeSpace::new(&scene).unwrap());
    let mut tether = TetherState::new(space, Vec2::new(rec.anchor[0], rec.anchor[1])).unwrap();
    for s in &rec.steps[..step] {
        tether.extend(&points(&s.path)[1..]).unwrap();
    }
    let goal = Vec2::new(rec.waypoints[step][0], rec.waypoints[step][1]);
    let model = Arc::new(
        DiffusionModel::from_bytes(
            &std::fs::read("models/dense2d.safetensors").unwrap(),
            &std::fs::read_to_string("models/dense2d.json").unwrap(),
        )
        .unwrap(),
    );
    let mut planner = TmpdPlanner::new(model);
    // `UNWIND=0|1` and `RETRIES=n` override the planner's settings.
    if let Ok(u) = std::env::var("UNWIND") {
        planner.cfg.unwind = u == "1";
    }
    if let Ok(r) = std::env::var("RETRIES") {
        planner.cfg.sampler.retries = r.parse().unwrap();
    }
    let req =
        PlanRequest { scene: &scene, robot_radius: rec.robot_radius, start: tether.end(), goal, tether: Some(&tether) };
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(derive_seed(rec.seed, trial as u64), step as u64));
    println!("before the step: max |W| {:.3}", tether.max_abs_winding());
    match planner.plan(&req, &StopCondition::time(60.0), &mut rng) {
        Ok(o) => println!("planned in {:.2} s, {} batches", o.stats.time_s, o.stats.batches.unwrap_or(0)),
        Err(e) => println!("failed: {e}"),
    }
    let Some(last) = &planner.last else { return };
    let sel = &last.selection;
    println!(
        "{} samples, {} free, {} classes, {} evaluated, tangle-free {}, max |W| {:.3}",
        last.samples.len(),
        last.free.len(),
        sel.classes.len(),
        sel.evaluated,
        sel.tangle_free,
        sel.max_abs_winding
    );
    for c in &sel.classes {
        let cand = last.candidate(c.candidate);
        let mut t = tether.clone();
        t.extend(&cand[1..]).unwrap();
        println!(
            "  class of {:3}: total {:7.3}, energy {:6.3}, length {:.3}, max |W| after {:.3}",
            c.members,
            c.total,
            c.topo_energy,
            c.length,
            t.max_abs_winding()
        );
    }
    if let Some(dir) = out {
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(format!("{dir}/scene.json"), scene.to_json_string()).unwrap();
        std::fs::write(format!("{dir}/history.json"), path_to_json_string(tether.history())).unwrap();
        for (k, s) in last.samples.iter().enumerate() {
            let name = if last.free.contains(&k) { "free" } else { "s" };
            std::fs::write(format!("{dir}/{name}{k}.json"), path_to_json_string(s)).unwrap();
        }
    }
}
