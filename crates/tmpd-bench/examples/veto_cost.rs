//! Issue 20's veto cost, paired: replays the steps of a lifelong run (the executed history of each
//! step as recorded, the step's own seed) and plans each one with the winding veto alone and with
//! the capstan veto too (`--veto both`, μ = 0.3, K = 5), in turn, `REPS` times each on one thread.
//! Per step it keeps the fastest time of each (the least disturbed by the machine), and per
//! planner it reports the median over the steps of `both / winding`, beside the medians of the
//! times themselves, and the median over the steps where both made the same search (the same path
//! after the same number of iterations: the cost of the checks alone):
//! `cargo run --release -p tmpd-bench --example veto_cost -- DIR OUT.json [REPS [PLANNERS]]`
//! (e.g. `docs/results/capstan-veto/topology-winding docs/results/capstan-veto/cost/paired.json`;
//! PLANNERS, comma-separated, default `topo-astar,topo-rrt,topo-vg`: TMPD's back-end takes the
//! veto too, e.g. on `docs/results/lifelong 1 tmpd`).
//! The steps replayed are those the run reached with the winding veto.
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use std::time::Instant;
use tmpd_bench::PlannerKind;
use tmpd_bench::lifelong::points;
use tmpd_diffusion::{DiffusionModel, Prior, VetoKind};
use tmpd_geom::{Scene, Vec2, derive_seed};
use tmpd_plan::{PlanRequest, StopCondition};
use tmpd_topo::{CapstanVeto, FreeSpace, TetherState};

/// The upper of the two middle values for an even count (as `step_profile`), NaN for none.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let topology = [PlannerKind::TopoAstar, PlannerKind::TopoRrt, PlannerKind::TopoVg];
    let (dir, out, reps, kinds) = match args.as_slice() {
        [d, o] => (d, o, 3, topology.to_vec()),
        [d, o, r] => (d, o, r.parse()?, topology.to_vec()),
        [d, o, r, p] => (d, o, r.parse()?, p.split(',').map(str::parse).collect::<Result<Vec<PlannerKind>, _>>()?),
        _ => return Err("usage: veto_cost DIR OUT.json [REPS [PLANNERS]]".into()),
    };
    let records = tmpd_bench::runner::read_trials(&std::path::Path::new(dir).join("trials.jsonl"))?;
    let mut report = serde_json::Map::new();
    for kind in kinds {
        let model = if kind.uses_model() { Some(Arc::new(DiffusionModel::shipped()?) as Arc<dyn Prior>) } else { None };
        let build = |veto: VetoKind| {
            let mut overrides = serde_json::Value::Null;
            kind.add_veto_kind(&mut overrides, veto, CapstanVeto::default());
            kind.build(model.clone(), &overrides)
        };
        let (mut winding, mut both) = (build(VetoKind::Winding)?, build(VetoKind::Both)?);
        let (mut ratios, mut same, mut tw, mut tb, mut failed) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), 0);
        let t0 = Instant::now();
        for rec in records.iter().filter(|r| r.planner == kind) {
            let scene = Scene::from_json_value(&rec.scene)?;
            let space = Arc::new(FreeSpace::new(&scene)?);
            let mut tether = TetherState::new(space, Vec2::new(rec.anchor[0], rec.anchor[1]))?;
            for (k, step) in rec.steps.iter().enumerate() {
                if !step.reached {
                    break;
                }
                let goal = Vec2::new(rec.waypoints[k][0], rec.waypoints[k][1]);
                let req = PlanRequest {
                    scene: &scene,
                    robot_radius: rec.robot_radius,
                    start: tether.end(),
                    goal,
                    tether: Some(&tether),
                };
                let seed = derive_seed(derive_seed(rec.seed, rec.trial as u64), k as u64);
                // One plan's time and its path and iterations (`None`: it failed).
                let time = |p: &mut Box<dyn tmpd_plan::Planner + Send>| {
                    let mut rng = ChaCha8Rng::seed_from_u64(seed);
                    let t = Instant::now();
                    let out = p.plan(&req, &StopCondition::time(30.0), &mut rng).ok();
                    (t.elapsed().as_secs_f64(), out.map(|o| (o.path, o.stats.iterations)))
                };
                let (mut best_w, mut best_b) = (f64::INFINITY, f64::INFINITY);
                let (mut got_w, mut got_b) = (None, None);
                for _ in 0..reps {
                    let (t, out) = time(&mut winding);
                    (best_w, got_w) = (best_w.min(t), out);
                    let (t, out) = time(&mut both);
                    (best_b, got_b) = (best_b.min(t), out);
                }
                failed += usize::from(got_b.is_none());
                // The same path after the same number of iterations: the same search, so the
                // ratio is the cost of the checks alone.
                if got_b.is_some() && got_w == got_b {
                    same.push(best_b / best_w);
                }
                ratios.push(best_b / best_w);
                tw.push(best_w);
                tb.push(best_b);
                tether.extend(&points(&step.path)[1..])?;
            }
        }
        let summary = serde_json::json!({
            "steps": ratios.len(),
            "both_failed_steps": failed,
            "ratio_median": median(ratios.clone()),
            "same_search_steps": same.len(),
            "same_search_ratio_median": median(same),
            "winding_time_median_s": median(tw),
            "both_time_median_s": median(tb),
            "wall_time_s": t0.elapsed().as_secs_f64(),
        });
        println!("{}: {summary}", kind.name());
        report.insert(kind.name().to_string(), summary);
    }
    let report = serde_json::json!({ "run": dir, "reps": reps, "capstan": CapstanVeto::default(), "planners": report });
    tmpd_io::write_text_atomic(std::path::Path::new(out), &serde_json::to_string_pretty(&report)?)?;
    Ok(())
}
